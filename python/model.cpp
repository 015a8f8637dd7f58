// gstdtt.Model: loading and saving, training from images and meshes, and detection with
// dtt-detect's pipeline and records; gstdtt.Ranker for ranked search.
#include "bindings.hpp"
#include "convert.hpp"

#include "dtt/camera_io.hpp"
#include "dtt/defaults.hpp"
#include "dtt/detection_json.hpp"
#include "dtt/matcher.hpp"
#include "dtt/model.hpp"
#include "dtt/nms.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/rank.hpp"
#include "dtt/refine.hpp"
#include "dtt/train.hpp"
#include "dtt/verify.hpp"
#ifdef DTT_HAVE_RENDER
#include "dtt/mesh_train.hpp"
#endif

#include <opencv2/imgproc.hpp>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

namespace gstdtt {

namespace {

// A model shared with the matchers that use it. Python threads may detect on one model while
// another trains it: training works on a copy and swaps it in, so a detection always sees one
// whole model (the one current when it started). Detections share one Matcher per model.
class PyModel {
 public:
  PyModel() : model_(std::make_shared<const dtt::Model>()) {}
  explicit PyModel(dtt::Model m) : model_(std::make_shared<const dtt::Model>(std::move(m))) {}

  std::shared_ptr<const dtt::Model> get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return model_;
  }
  void set(std::shared_ptr<const dtt::Model> m) {
    std::lock_guard<std::mutex> lock(mu_);
    model_ = std::move(m);
    matcher_.reset();
  }
  // The matcher of the current model, made on first use (call without the GIL).
  std::pair<std::shared_ptr<const dtt::Model>, std::shared_ptr<const dtt::Matcher>> matcher() {
    std::shared_ptr<const dtt::Model> m;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (matcher_) return {model_, matcher_};
      m = model_;
    }
    auto made = std::make_shared<const dtt::Matcher>(m);
    std::lock_guard<std::mutex> lock(mu_);
    if (model_ == m && !matcher_) matcher_ = made;
    return {m, made};
  }
  // Adds object `name` to a copy of the model and runs train(copy, object_id) on it (call without
  // the GIL); swaps the copy in when it kept templates, else throws std::invalid_argument with
  // `none_learnt` and leaves the model as it was. Returns train's stats; `secs` its time.
  template <typename Train>
  auto trainCopy(const std::string& name, const std::string& source, const std::string& none_learnt, double& secs,
                 Train train) {
    // Held for the whole training, so that two trainings of one model keep each other's templates.
    std::lock_guard<std::mutex> lock(train_mu_);
    dtt::Model copy = *get();
    const int object_id = copy.addObject(name, source);
    const auto t0 = std::chrono::steady_clock::now();
    auto stats = train(copy, object_id);
    secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (stats.kept == 0) throw std::invalid_argument(none_learnt + "; the model is unchanged");
    set(std::make_shared<const dtt::Model>(std::move(copy)));
    return stats;
  }

 private:
  mutable std::mutex mu_;
  std::mutex train_mu_;
  std::shared_ptr<const dtt::Model> model_;
  std::shared_ptr<const dtt::Matcher> matcher_;
};

// The ranking network; one ranking at a time per network.
class PyRanker {
 public:
  explicit PyRanker(const std::string& path) : ranker(path) {}
  dtt::Ranker ranker;
  std::mutex mu;
};

py::dict paramsDict(const dtt::Params& p) {
  py::dict d;
  d["pyramid"] = py::tuple(py::cast(p.T));
  d["weak_threshold"] = p.weak_threshold;
  d["strong_threshold"] = p.strong_threshold;
  d["vote"] = p.vote_min;
  d["blur"] = p.blur_ksize;
  return d;
}

py::object cameraDict(const dtt::Camera& c) {
  if (!c.valid) return py::none();
  py::dict d;
  d["fx"] = c.fx;
  d["fy"] = c.fy;
  d["cx"] = c.cx;
  d["cy"] = c.cy;
  d["width"] = c.width;
  d["height"] = c.height;
  return std::move(d);
}

// A camera from a path (dtt::loadCamera) or a dict in one of the files' forms (dtt::parseCamera).
dtt::Camera cameraArg(const py::handle& obj) {
  if (py::isinstance<py::dict>(obj)) {
    const std::string text = fromPython(obj, "camera").dump();
    return dtt::parseCamera(text, "camera dict");
  }
  const std::string path = pathArg(obj, "camera");
  requireExists(path);
  py::gil_scoped_release nogil;
  return dtt::loadCamera(path);
}

std::string joinNames(const py::handle& obj, const char* what) {
  if (obj.is_none()) return "";
  if (py::isinstance<py::str>(obj)) return obj.cast<std::string>();
  std::string s;
  for (const py::handle& e : obj) {
    if (!py::isinstance<py::str>(e)) typeError(std::string(what) + " must be a str or a list of str");
    s += (s.empty() ? "" : ",") + e.cast<std::string>();
  }
  return s;
}

std::string objectList(const dtt::Model& m) {
  std::string s;
  for (size_t i = 0; i < m.objects.size() && i < 5; ++i) s += (i ? ", " : "") + m.objects[i].name;
  if (m.objects.size() > 5) s += ", ...";
  return s;
}

// ---- training ---------------------------------------------------------------------------------

py::dict trainImage(PyModel& self, const py::handle& image_obj, const py::handle& mask_obj, const std::string& name,
                    const py::object& box_obj, bool auto_mask, const py::handle& rotations_obj,
                    const py::handle& scales_obj, int features, double min_difference, const std::string& source) {
  if (name.empty()) valueError("name must not be empty");
  const bool has_mask = !mask_obj.is_none(), has_box = !box_obj.is_none();
  if (has_mask && (auto_mask || has_box)) valueError("give mask, or box and/or auto_mask, not both");
  if (!has_mask && !auto_mask && !has_box) valueError("give mask, box or auto_mask=True");
  ArraySpec is;
  is.bgra = true;
  MatView image = toMat(image_obj, is);
  MatView mask;
  if (has_mask) {
    ArraySpec ms;
    ms.what = "mask";
    ms.bgr = false;
    ms.allow_bool = true;
    mask = toMat(mask_obj, ms);
    if (mask.mat.size() != image.mat.size())
      valueError("mask is " + std::to_string(mask.mat.cols) + "x" + std::to_string(mask.mat.rows) +
                 " but the image is " + std::to_string(image.mat.cols) + "x" + std::to_string(image.mat.rows));
  }
  cv::Rect box;
  if (has_box) {
    std::vector<int> b;
    try {
      b = box_obj.cast<std::vector<int>>();
    } catch (const py::cast_error&) {
      typeError("box must be a sequence of 4 ints (x, y, w, h)");
    }
    if (b.size() != 4 || b[2] <= 0 || b[3] <= 0 || b[0] < 0 || b[1] < 0)
      valueError("box must be (x, y, w, h) with w, h > 0 and x, y >= 0");
    box = cv::Rect(b[0], b[1], b[2], b[3]);
    if ((box & cv::Rect(0, 0, image.mat.cols, image.mat.rows)) != box)
      valueError("box lies outside the " + std::to_string(image.mat.cols) + "x" + std::to_string(image.mat.rows) +
                 " image");
  }
  dtt::TrainOptions opt;
  opt.rotations = rangeArg(rotations_obj, "rotations", true);
  opt.scales = rangeArg(scales_obj, "scales", true);
  if (opt.scales.min <= 0) valueError("scales must be positive");
  if (features < 8 || features > 8192) valueError("features must be 8..8192");
  if (!(min_difference >= 0 && min_difference <= 100)) valueError("min_difference must be 0..100 (percent)");
  opt.features.num_features = features;
  opt.min_difference = static_cast<float>(min_difference);

  dtt::TrainStats st;
  double secs = 0;
  {
    py::gil_scoped_release nogil;
    // The mask as dtt-train makes it: given, the box, or segmented (alpha first, as the tool).
    cv::Mat m = mask.mat;
    if (!has_mask) {
      const cv::Mat& img = image.mat;
      const cv::Rect roi = box.area() > 0 ? box : cv::Rect(0, 0, img.cols, img.rows);
      m = cv::Mat::zeros(img.size(), CV_8U);
      bool from_alpha = false;
      if (!auto_mask) {
        m(roi).setTo(255);
      } else if (img.channels() == 4) {
        cv::Mat alpha;
        cv::extractChannel(img(roi), alpha, 3);
        double lo = 0, hi = 0;
        cv::minMaxLoc(alpha, &lo, &hi);
        if (lo != hi) {
          m(roi).setTo(255, alpha > 127);
          from_alpha = true;
        }
      }
      if (auto_mask && !from_alpha) dtt::autoMask(img(roi)).copyTo(m(roi));
    }
    if (cv::countNonZero(m) == 0) throw std::invalid_argument("the object mask is empty");
    st = self.trainCopy(name, source, "no template could be learnt (too few strong gradients in the object)", secs,
                        [&](dtt::Model& copy, int object_id) {
                          return dtt::trainFromImage(copy, object_id, image.mat, m, opt);
                        });
  }
  py::dict d;
  d["generated"] = st.generated;
  d["kept"] = st.kept;
  d["rejected_similar"] = st.rejected_similar;
  d["rejected_weak"] = st.rejected_weak;
  d["seconds"] = secs;
  return d;
}

py::dict trainMesh(PyModel& self, const py::handle& mesh_obj, const py::handle& camera_obj, const std::string& name,
                   int subdivisions, const py::handle& elevation, const py::handle& azimuth, const py::handle& inplane,
                   const py::handle& distances, int features) {
#ifndef DTT_HAVE_RENDER
  (void)self, (void)mesh_obj, (void)camera_obj, (void)name, (void)subdivisions, (void)elevation, (void)azimuth;
  (void)inplane, (void)distances, (void)features;
  throw py::value_error(
      "this build of gstdtt cannot learn from meshes (Assimp or OSMesa were missing when gst-dtt was built)");
#else
  if (name.empty()) valueError("name must not be empty");
  const std::string mesh_path = pathArg(mesh_obj, "mesh");
  requireExists(mesh_path);
  if (subdivisions < 0 || subdivisions > 6) valueError("subdivisions must be 0..6");
  if (features < 8 || features > 8192) valueError("features must be 8..8192");
  dtt::ViewSampling vs;
  vs.subdivisions = subdivisions;
  const dtt::Range el = rangeArg(elevation, "elevation", false), az = rangeArg(azimuth, "azimuth", false);
  vs.elevation_min = el.min, vs.elevation_max = el.max;
  vs.azimuth_min = az.min, vs.azimuth_max = az.max;
  vs.inplane = rangeArg(inplane, "inplane", true);
  vs.distances.clear();
  if (py::isinstance<py::float_>(distances) || py::isinstance<py::int_>(distances)) {
    vs.distances.push_back(distances.cast<double>());
  } else {
    try {
      for (const py::handle& d : distances) vs.distances.push_back(d.cast<double>());
    } catch (const py::cast_error&) {
      typeError("distances must be a number or a sequence of numbers (mm)");
    }
  }
  for (double d : vs.distances)
    if (!(d > 0) || !std::isfinite(d)) valueError("distances must be positive millimetres");
  if (vs.distances.empty()) valueError("distances must not be empty");
  if (const std::string e = vs.validate(); !e.empty()) valueError(e);
  const dtt::Camera camera = cameraArg(camera_obj);
  dtt::FeatureParams fp;
  fp.num_features = features;

  dtt::MeshTrainStats st;
  double secs = 0;
  {
    py::gil_scoped_release nogil;
    const dtt::Mesh mesh = dtt::loadMesh(mesh_path);
    st = self.trainCopy(name, mesh_path, "no template could be learnt from " + mesh_path, secs,
                        [&](dtt::Model& copy, int object_id) {
                          return dtt::trainFromMesh(copy, object_id, mesh, camera, vs, fp);
                        });
  }
  py::dict d;
  d["views"] = st.views;
  d["kept"] = st.kept;
  d["rejected_weak"] = st.rejected_weak;
  d["render_ms"] = st.render_ms;
  d["template_ms"] = st.template_ms;
  d["seconds"] = secs;
  return d;
#endif
}

// ---- detection --------------------------------------------------------------------------------

struct DetectArgs {
  float threshold = dtt::defaults::kThreshold;
  float nms = dtt::defaults::kNmsIou;
  std::string nms_mode = "per-object", nms_overlap = "box", refine = "none";
  float min_fit = dtt::RefineOptions().min_fit;
  bool contour = false;
  float color_check = dtt::defaults::kColorCheck;
  int max_detections = dtt::defaults::kMaxDetections;
  int max_per_object = 0;
  std::string search = "all", method = "auto";
  int threads = dtt::defaults::kThreads;
  bool plain_scores = false;
  int top_k = 0;
  double min_score = 0;
  float rank_confidence = dtt::defaults::kRankConfidence;
  double verify_weight = dtt::VerifyOptions().weight;
  int cascade_best = dtt::defaults::kCascadeBest;
};

void checkRange(double v, double lo, double hi, const char* what) {
  if (!(v >= lo && v <= hi))
    valueError(std::string(what) + " must be " + py::str(py::float_(lo)).cast<std::string>() + ".." +
               py::str(py::float_(hi)).cast<std::string>() + ", got " + py::str(py::float_(v)).cast<std::string>());
}

py::list detect(PyModel& self, const py::handle& image_obj, const DetectArgs& a, const py::handle& objects_obj,
                const py::handle& camera_obj, PyRanker* ranker, PyRanker* verifier) {
  // dtt-detect's flags, checked as it checks them.
  checkRange(a.threshold, 0, 100, "threshold");
  checkRange(a.color_check, 0, 1, "color_check");
  checkRange(a.nms, 0, 1, "nms");
  checkRange(a.min_fit, 0, 1, "min_fit");
  checkRange(a.min_score, 0, 1, "min_score");
  checkRange(a.rank_confidence, 0, 1, "rank_confidence");
  checkRange(a.verify_weight, 0, 100, "verify_weight");
  if (a.max_detections < 0 || a.max_detections > 1000000) valueError("max_detections must be 0..1000000");
  if (a.max_per_object < 0 || a.max_per_object > 1000000) valueError("max_per_object must be 0..1000000");
  if (a.threads < 1 || a.threads > 256) valueError("threads must be 1..256");
  if (a.top_k < 0 || a.top_k > 1000000) valueError("top_k must be 0..1000000");
  if (a.cascade_best < 0 || a.cascade_best > 64) valueError("cascade_best must be 0..64");
  dtt::MatchOptions opt;
  opt.threshold = a.threshold;
  opt.color_check = a.color_check;
  opt.threads = a.threads;
  opt.calibrated = !a.plain_scores;
  opt.rank_confidence = a.rank_confidence;
  opt.cascade_best = a.cascade_best;
  if (a.method != "auto" && a.method != "exhaustive") valueError("method must be 'auto' or 'exhaustive'");
  opt.method = a.method == "auto" ? dtt::MatchMethod::Auto : dtt::MatchMethod::Exhaustive;
  if (a.search != "all" && a.search != "first-match" && a.search != "ranked")
    valueError("search must be 'all', 'first-match' or 'ranked'");
  opt.search = a.search == "all"      ? dtt::SearchMode::All
               : a.search == "ranked" ? dtt::SearchMode::Ranked
                                      : dtt::SearchMode::FirstMatch;
  if (opt.search == dtt::SearchMode::Ranked && !ranker) valueError("search='ranked' needs ranker=gstdtt.Ranker(...)");
  dtt::NmsOptions nms_opt;
  nms_opt.iou = a.nms;
  nms_opt.max_detections = a.max_detections;
  nms_opt.max_per_object = a.max_per_object;
  if (!dtt::parseNmsMode(a.nms_mode, nms_opt.mode))
    valueError("nms_mode must be 'per-object', 'across-objects' or 'largest-wins'");
  if (!dtt::parseNmsOverlap(a.nms_overlap, nms_opt.overlap)) valueError("nms_overlap must be 'box', 'rbox' or 'mask'");
  dtt::RefineOptions refine;
  if (!dtt::parseRefineMode(a.refine, refine.mode)) valueError("refine must be 'none', 'fast' or 'full'");
  refine.min_fit = a.min_fit;

  ArraySpec is;
  const MatView image = toMat(image_obj, is);
  const std::shared_ptr<const dtt::Model> snapshot = self.get();
  std::string objects_error;
  if (!snapshot->objectIds(joinNames(objects_obj, "objects"), opt.objects, objects_error))
    valueError("objects: " + objects_error);
  const dtt::Camera camera = camera_obj.is_none() ? snapshot->camera : cameraArg(camera_obj);
  std::vector<std::string> ranked_names;
  if (ranker)
    for (size_t id = 0; id < snapshot->objects.size(); ++id)
      if (opt.objects.empty() || std::count(opt.objects.begin(), opt.objects.end(), static_cast<int>(id)))
        ranked_names.push_back(snapshot->objects[id].name);

  nlohmann::json arr = nlohmann::json::array();
  {
    py::gil_scoped_release nogil;
    // The model and matcher together (the matcher of this very model); options were checked on
    // the snapshot, which the matcher's model equals unless a training swapped it in between.
    auto [model, matcher] = self.matcher();
    if (model != snapshot) {
      // Object ids may differ in the new model: look the names up again.
      std::string names;
      for (int id : opt.objects) names += (names.empty() ? "" : ",") + snapshot->objects[id].name;
      if (!model->objectIds(names, opt.objects, objects_error)) throw std::invalid_argument("objects: " + objects_error);
    }
    std::vector<dtt::RegionRanking> rankings;
    if (ranker) {
      std::lock_guard<std::mutex> lock(ranker->mu);
      rankings = {dtt::RegionRanking{cv::Rect2d(), ranker->ranker.rank(image.mat, cv::Rect2d(), ranked_names)}};
      dtt::trimRanking(rankings[0].objects, a.top_k, a.min_score);
    }
    dtt::PyramidBuilder builder(model->params);
    builder.setColorMaps(opt.color_check > 0);
    auto pyr = builder.build(image.mat);
    std::vector<dtt::Match> raw = dtt::matchRanked(*matcher, *pyr, opt, rankings);
    raw = dtt::refineMatches(image.mat, *model, raw, refine);
    std::vector<dtt::Match> dets = dtt::nms(raw, nms_opt, model.get());
    if (verifier) {
      dtt::VerifyOptions vo;
      vo.weight = a.verify_weight;
      vo.threshold = a.threshold;
      std::lock_guard<std::mutex> lock(verifier->mu);
      dets = dtt::verifyByRanking(dets, *model, verifier->ranker, image.mat, vo);
    }
    for (const dtt::Match& m : dets) {
      const dtt::Pose pose = dtt::estimatePose(*model, m, &camera);
      arr.push_back(dtt::toJson(dtt::makeRecord(*model, m, &pose, a.contour)));
    }
  }
  return toPython(arr).cast<py::list>();
}

// A float default as the double with the same short decimal text (0.4f shows as 0.4, not
// 0.4000000059604645, in signatures), which converts back to the very same float.
double shown(float f) { return std::round(static_cast<double>(f) * 1e6) / 1e6; }

std::unique_ptr<PyModel> loadModel(const py::handle& path_obj) {
  const std::string path = pathArg(path_obj, "path");
  requireExists(path);
  py::gil_scoped_release nogil;
  return std::make_unique<PyModel>(dtt::loadModel(path));
}

py::list templatesList(const dtt::Model& m) {
  py::list l;
  for (const dtt::Template& t : m.templates) {
    py::dict d;
    d["id"] = t.id;
    d["object"] = t.object_id >= 0 && t.object_id < static_cast<int>(m.objects.size()) ? m.objects[t.object_id].name : "?";
    d["view_id"] = t.view_id;
    d["rotation"] = t.rotation;
    d["scale"] = t.scale;
    d["box"] = py::make_tuple(t.box.x, t.box.y, t.box.width, t.box.height);
    d["features"] = t.levels.empty() ? 0 : static_cast<int>(t.levels[0].features.size());
    d["levels"] = static_cast<int>(t.levels.size());
    d["posed"] = t.pose.valid;
    d["colors"] = static_cast<int>(t.colors.size());
    d["has_shape"] = t.shape_id >= 0;
    l.append(d);
  }
  return l;
}

}  // namespace

void defineModel(py::module_& m) {
  py::class_<PyRanker>(m, "Ranker", R"doc(
The ranking network of dtt-rank-train (its .json descriptor), for detect(ranker=...):
search='first-match' then tries the objects in the network's order, and search='ranked' matches
only the top_k objects it ranks first, as dtt-detect --rank.
)doc")
      .def(py::init([](const py::handle& path) {
             const std::string p = pathArg(path, "path");
             requireExists(p);
             py::gil_scoped_release nogil;
             return std::make_unique<PyRanker>(p);
           }),
           py::arg("path"), "Loads the descriptor and its network. Raises RankerError naming the file.")
      .def(
          "rank",
          [](PyRanker& self, const py::handle& image_obj, const py::object& objects) {
            ArraySpec is;
            const MatView image = toMat(image_obj, is);
            std::vector<std::string> names;
            if (!objects.is_none())
              for (const py::handle& o : objects) {
                if (!py::isinstance<py::str>(o)) typeError("objects must be a list of str");
                names.push_back(o.cast<std::string>());
              }
            std::vector<dtt::ObjectScore> scores;
            {
              py::gil_scoped_release nogil;
              std::lock_guard<std::mutex> lock(self.mu);
              scores = self.ranker.rank(image.mat, cv::Rect2d(), names);
            }
            py::list l;
            for (const auto& s : scores) {
              py::dict d;
              d["object"] = s.object;
              d["score"] = s.score;
              l.append(d);
            }
            return l;
          },
          py::arg("image"), py::arg("objects") = py::none(),
          "rank(image, objects=None) -> list of {'object', 'score'}, best first: the whole frame ranked, "
          "as dtt-detect's \"ranking\" field (objects: names to rank, None = all the network knows).");

  py::class_<PyModel>(m, "Model", R"doc(
A gst-dtt model: objects and their gradient-orientation templates (LINE-2D / DTT), the pyramid
parameters they were learnt with, and for mesh-learnt objects the camera.

Model() is an empty model; its keyword arguments set the parameters of the pyramid the
templates are learnt on (dtt-train's --pyramid, --weak-threshold, --strong-threshold, --vote,
--blur; a loaded model keeps its own). Train it with train_image() or train_mesh() (each call
adds one object, or more templates to an object of the same name), save() it, and detect()
objects in frames. The methods release the GIL while they work; one model may be used by many
threads at once (a training swaps in the new model when it is done).

Images are numpy uint8 arrays: HxW grey or HxWx3 BGR (OpenCV's order; train_image also takes
HxWx4 BGRA). Arrays whose rows are packed (C-contiguous ones, and crops of them) are used in
place without copying; other layouts (Fortran order, column steps such as img[:, ::2] or
img[..., ::-1]) are copied once. The array must not be changed while a call runs on it.
)doc")
      .def(py::init([](const std::vector<int>& pyramid, float weak_threshold, float strong_threshold, int vote,
                       int blur) {
             dtt::Model model;
             model.params.T = pyramid;
             model.params.weak_threshold = weak_threshold;
             model.params.strong_threshold = strong_threshold;
             model.params.vote_min = vote;
             model.params.blur_ksize = blur;
             if (const std::string e = model.params.validate(); !e.empty()) valueError(e);
             return std::make_unique<PyModel>(std::move(model));
           }),
           py::kw_only(), py::arg("pyramid") = dtt::Params().T, py::arg("weak_threshold") = shown(dtt::Params().weak_threshold),
           py::arg("strong_threshold") = shown(dtt::Params().strong_threshold), py::arg("vote") = dtt::Params().vote_min,
           py::arg("blur") = dtt::Params().blur_ksize,
           "Model(*, pyramid=(4, 8), weak_threshold=10.0, strong_threshold=55.0, vote=5, blur=5): an empty model.")
      .def_static("load", &loadModel, py::arg("path"), R"doc(
load(path) -> Model: reads a model file (dtt-train's, or save()'s).

Raises FileNotFoundError when the file does not exist and ModelError (naming the file and what
is wrong: truncated, corrupt, checksum mismatch, newer format...) when it is not a valid model.
)doc")
      .def_static(
          "from_bytes",
          [](const py::bytes& data, const std::string& name) {
            std::string bytes = data;
            py::gil_scoped_release nogil;
            return std::make_unique<PyModel>(dtt::parseModel(bytes.data(), bytes.size(), name));
          },
          py::arg("data"), py::arg("name") = "model",
          "from_bytes(data, name='model') -> Model: a model file's bytes (name stands for the file in errors).")
      .def(
          "save",
          [](PyModel& self, const py::handle& path_obj) {
            const std::string path = pathArg(path_obj, "path");
            const auto model = self.get();
            py::gil_scoped_release nogil;
            dtt::saveModel(*model, path);
          },
          py::arg("path"),
          "save(path): writes the model atomically (temporary file in the same folder, fsync, rename), "
          "as dtt-train does. Raises ModelError naming the file when it cannot.")
      .def(
          "to_bytes",
          [](PyModel& self) {
            std::vector<char> b;
            {
              const auto model = self.get();
              py::gil_scoped_release nogil;
              b = dtt::modelBytes(*model);
            }
            return py::bytes(b.data(), b.size());
          },
          "to_bytes() -> bytes: the bytes save() writes.")
      .def(
          "train_image",
          [](PyModel& self, const py::handle& image, const py::handle& mask, const std::string& name,
             const py::object& box, bool auto_mask, const py::handle& rotations, const py::handle& scales, int features,
             double min_difference, const std::string& source) {
            return trainImage(self, image, mask, name, box, auto_mask, rotations, scales, features, min_difference,
                              source);
          },
          py::arg("image"), py::arg("mask") = py::none(), py::kw_only(), py::arg("name"), py::arg("box") = py::none(),
          py::arg("auto_mask") = false, py::arg("rotations") = py::make_tuple(0, 0, 1),
          py::arg("scales") = py::make_tuple(1, 1, 1), py::arg("features") = 63, py::arg("min_difference") = 6.0,
          py::arg("source") = "", R"doc(
train_image(image, mask=None, *, name, box=None, auto_mask=False, rotations=(0, 0, 1),
            scales=(1, 1, 1), features=63, min_difference=6.0, source='') -> dict

Learns rotated and scaled views of the object in `image` as templates of object `name`
(dtt-train --image, --method line2d, with its defaults). The object is given by `mask` (HxW
uint8, non-zero = object, or bool), or by `box` (x, y, w, h), or segmented with auto_mask=True
from a uniform background or the image's alpha channel (inside `box` when given).
rotations: (min, max, step) degrees, or one angle; scales: (min, max, step) or one scale;
features: features per template (8..8192); min_difference: percent a view must differ from the
kept ones. `source` is recorded as where the object came from.

Returns the statistics: {'generated': views tried, 'kept': templates added, 'rejected_similar',
'rejected_weak', 'seconds'}. Raises ValueError (and leaves the model unchanged) when no template
could be learnt.
)doc")
      .def("train_mesh", &trainMesh, py::arg("mesh"), py::kw_only(), py::arg("camera"), py::arg("name"),
           py::arg("subdivisions") = 2, py::arg("elevation") = py::make_tuple(0, 90),
           py::arg("azimuth") = py::make_tuple(0, 360), py::arg("inplane") = py::make_tuple(0, 0, 1),
           py::arg("distances") = py::make_tuple(600), py::arg("features") = 63, R"doc(
train_mesh(mesh, *, camera, name, subdivisions=2, elevation=(0, 90), azimuth=(0, 360),
           inplane=(0, 0, 1), distances=(600,), features=63) -> dict

Learns object `name` from a 3D mesh (PLY, OBJ, STL, in millimetres) rendered off-screen from the
views of a subdivided icosahedron (dtt-train --mesh, with its defaults); each view becomes a
template with its 6D pose. camera: an intrinsics JSON file (BOP camera.json or
scene_camera.json) or a dict such as {'fx': ..., 'fy': ..., 'cx': ..., 'cy': ...,
'width': ..., 'height': ...}. elevation and azimuth: (min, max) degrees; inplane: (min, max, step)
degrees; distances: camera distances in mm.

Returns {'views', 'kept', 'rejected_weak', 'render_ms', 'template_ms', 'seconds'}. Raises
ValueError when this build has no mesh support (gstdtt.HAVE_MESH is False), MeshError or
CameraError naming a bad file, FileNotFoundError for a missing one.
)doc")
      .def(
          "detect",
          [](PyModel& self, const py::handle& image, float threshold, float nms, const std::string& nms_mode,
             const std::string& nms_overlap, const std::string& refine, float min_fit, bool contour, float color_check,
             int max_detections, const py::object& objects, const std::string& search, PyRanker* ranker, int top_k,
             double min_score, float rank_confidence, int threads, const std::string& method, bool plain_scores,
             const py::object& camera, PyRanker* verify, double verify_weight, int max_per_object, int cascade_best) {
            DetectArgs a;
            a.threshold = threshold;
            a.nms = nms;
            a.nms_mode = nms_mode;
            a.nms_overlap = nms_overlap;
            a.refine = refine;
            a.min_fit = min_fit;
            a.contour = contour;
            a.color_check = color_check;
            a.max_detections = max_detections;
            a.search = search;
            a.top_k = top_k;
            a.min_score = min_score;
            a.rank_confidence = rank_confidence;
            a.threads = threads;
            a.method = method;
            a.plain_scores = plain_scores;
            a.verify_weight = verify_weight;
            a.max_per_object = max_per_object;
            a.cascade_best = cascade_best;
            return detect(self, image, a, objects, camera, ranker, verify);
          },
          py::arg("image"), py::kw_only(), py::arg("threshold") = shown(dtt::defaults::kThreshold),
          py::arg("nms") = shown(dtt::defaults::kNmsIou), py::arg("nms_mode") = "per-object", py::arg("nms_overlap") = "box",
          py::arg("refine") = "none", py::arg("min_fit") = shown(dtt::RefineOptions().min_fit), py::arg("contour") = false,
          py::arg("color_check") = shown(dtt::defaults::kColorCheck), py::arg("max_detections") = dtt::defaults::kMaxDetections,
          py::arg("objects") = py::none(), py::arg("search") = "all", py::arg("ranker") = nullptr,
          py::arg("top_k") = 0, py::arg("min_score") = 0.0,
          py::arg("rank_confidence") = shown(dtt::defaults::kRankConfidence), py::arg("threads") = dtt::defaults::kThreads,
          py::arg("method") = "auto", py::arg("plain_scores") = false, py::arg("camera") = py::none(),
          py::arg("verify") = nullptr, py::arg("verify_weight") = dtt::VerifyOptions().weight,
          py::arg("max_per_object") = 0, py::arg("cascade_best") = dtt::defaults::kCascadeBest, R"doc(
detect(image, *, threshold=80.0, nms=0.4, nms_mode='per-object', nms_overlap='box',
       refine='none', min_fit=0.5, contour=False, color_check=0.0, max_detections=0,
       objects=None, search='all', ranker=None, top_k=0, min_score=0.0, rank_confidence=0.7,
       threads=1, method='auto', plain_scores=False, camera=None, verify=None,
       verify_weight=2.0, max_per_object=0, cascade_best=0) -> list of dict

Finds the model's objects in `image` (HxW grey or HxWx3 BGR uint8) exactly as dtt-detect does,
with its options and defaults: the result is the "detections" list of dtt-detect's JSON line for
the same frame, one dict per detection: {'object', 'score', 'box': [x, y, w, h],
'rbox': [cx, cy, w, h, angle], 'template_id', 'rotation', 'scale', 'view_id'} plus 'placement',
'refined', 'fit', 'contour' and 'pose' ({'R': 9 numbers row-major, 't': mm}) where they apply.
(dtt-detect reads files as BGR; gstdtt.imread(path) reads them the same way.)

threshold: minimum score in percent; nms: IoU above which the weaker detection goes (1 = off);
nms_mode: 'per-object', 'across-objects' or 'largest-wins'; nms_overlap: 'box', 'rbox' or
'mask'; refine: 'none', 'fast' or 'full' sub-pixel refinement of image-learnt parts, dropping
those that fit under min_fit; contour: add each outline; color_check: minimum colour agreement
0..1 (0 = off); max_detections: keep the best N (0 = all); max_per_object: keep the best N of
each object (0 = all; bounds verify's crops); objects: names to look for (list or
comma string; None = all); search: 'all', 'first-match' or 'ranked' (needs ranker; top_k and
min_score trim its ranking; with 'first-match', a detection ends the search once the objects
tried hold rank_confidence of the ranking's scores, 0 = at the first); threads: matching threads; method: 'auto' (the model's cascades)
or 'exhaustive'; cascade_best: with 'auto', only the K templates of a cluster that score best at
a window passing its cascade go on (0 = all); plain_scores: ignore calibrated scores; camera: intrinsics (path or dict) for
the poses, default the model's; verify: a gstdtt.Ranker that rescores each detection after NMS
(score + verify_weight * ln p of its object in its box; those under threshold are dropped), as
dtt-detect --verify.
)doc")
      .def_property_readonly(
          "objects",
          [](PyModel& self) {
            py::list l;
            for (const auto& o : self.get()->objects) l.append(o.name);
            return l;
          },
          "The object names, in the model's order.")
      .def_property_readonly(
          "sources",
          [](PyModel& self) {
            py::dict d;
            for (const auto& o : self.get()->objects) d[py::str(o.name)] = o.source;
            return d;
          },
          "{object name: where it was learnt from (image or mesh path, or train_image's source)}.")
      .def_property_readonly("num_objects", [](PyModel& self) { return self.get()->objects.size(); },
                             "Number of objects.")
      .def_property_readonly("num_templates", [](PyModel& self) { return self.get()->templates.size(); },
                             "Number of templates, all objects together.")
      .def(
          "template_count",
          [](PyModel& self, const std::string& name) {
            const auto model = self.get();
            const int id = model->findObject(name);
            if (id < 0) throw py::key_error("the model has no object \"" + name + "\"");
            return model->templateCount(id);
          },
          py::arg("name"), "template_count(name) -> int: the templates of one object (KeyError when unknown).")
      .def("templates", [](PyModel& self) { return templatesList(*self.get()); },
           "templates() -> list of dict: per template its id, object, view_id, rotation, scale, box (x, y, w, h "
           "relative to its origin), level-0 features, levels, posed, colors (colour samples), has_shape.")
      .def_property_readonly("params", [](PyModel& self) { return paramsDict(self.get()->params); },
                             "The pyramid parameters: {'pyramid', 'weak_threshold', 'strong_threshold', 'vote', 'blur'}.")
      .def_property_readonly("camera", [](PyModel& self) { return cameraDict(self.get()->camera); },
                             "The camera mesh templates were rendered with ({'fx', 'fy', 'cx', 'cy', 'width', "
                             "'height'}), or None.")
      .def_property_readonly("has_cascades", [](PyModel& self) { return !self.get()->cascades.empty(); },
                             "Whether the model has DTT-OPT cascades.")
      .def_property_readonly("calibrated", [](PyModel& self) { return !self.get()->calibration.empty(); },
                             "Whether the model has calibrated scores.")
      .def("__repr__", [](PyModel& self) {
        const auto model = self.get();
        return "<gstdtt.Model: " + std::to_string(model->objects.size()) + " object" +
               (model->objects.size() == 1 ? "" : "s") + (model->objects.empty() ? "" : " (" + objectList(*model) + ")") +
               ", " + std::to_string(model->templates.size()) + " template" + (model->templates.size() == 1 ? "" : "s") +
               ", pyramid " + model->params.spreadingText() + ">";
      });
}

}  // namespace gstdtt
