// dtt-train: learns an object's templates from an image and adds them to a model file.
#include "cli.hpp"

#include "dtt/learn/calibration.hpp"
#include "dtt/learn/dtt_opt.hpp"
#include "dtt/learn/dtt_train.hpp"
#include "dtt/learn/view_positives.hpp"
#include "dtt/model.hpp"
#include "dtt/train.hpp"
#ifdef DTT_HAVE_RENDER
#include "dtt/camera_io.hpp"
#include "dtt/mesh_train.hpp"
#endif

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sys/stat.h>

namespace {

const char* kTool = "dtt-train";

void help() {
  std::printf(
      "Usage: dtt-train --image IMG (--mask MASK | --auto-mask) --name NAME --output MODEL [options]\n"
      "       dtt-train --mesh MESH --camera CAMERA.json --name NAME --output MODEL [view options]\n"
      "       dtt-train --upgrade MODEL [--output OUT] [--clusters K] [--negatives DIR]\n"
      "Learns templates of one object and writes them to MODEL. When MODEL exists, the object is\n"
      "added to it (one model holds many objects) unless --overwrite is given.\n\n"
      "Input:\n"
      "  --image IMG           training image (8-bit grey, colour, or colour with alpha)\n"
      "  --mask MASK           object mask, same size (non-zero = object)\n"
      "  --auto-mask           segment the object from a uniform background (or use IMG's alpha\n"
      "                        channel when it is not the same everywhere)\n"
      "  --box X,Y,W,H         the object's box: alone, the box is the mask; with --auto-mask, the\n"
      "                        segmentation runs inside the box only\n"
      "  --name NAME           object name\n"
      "From a 3D mesh (PLY, OBJ, STL; per-vertex colour used when present):\n"
      "  --mesh MESH           mesh in millimetres; each rendered view becomes a posed template\n"
      "  --camera FILE         intrinsics JSON: {\"fx\",\"fy\",\"cx\",\"cy\",...} or a BOP scene_camera.json\n"
      "  --subdivisions N      icosahedron subdivisions of the view sphere, 0..6 (default 2: 162 points)\n"
      "  --elevation MIN:MAX   elevation range in degrees (default 0:90, the upper hemisphere)\n"
      "  --azimuth MIN:MAX     azimuth range in degrees (default 0:360)\n"
      "  --inplane MIN:MAX:STEP  in-plane rotations of the camera in degrees (default 0:0:1)\n"
      "  --distances D1,D2,..  camera distances in mm (default 600)\n"
      "Views:\n"
      "  --rotations MIN:MAX:STEP   in-plane rotations in degrees (default 0:0:1)\n"
      "  --scales MIN:MAX:STEP      scales (default 1:1:1)\n"
      "  --features N          features per template (default 63; more than 63 works)\n"
      "  --min-difference PCT  keep a view only if it differs this much from kept ones (default 6)\n"
      "Method:\n"
      "  --method M            line2d (default), dtt or dtt-opt. dtt: learn --dtt-candidates times the\n"
      "                        features, then keep --features of them by a linear SVM against clutter\n"
      "                        (positives: the view jittered and pasted on the negatives). dtt-opt:\n"
      "                        dtt, then the object's templates clustered and a boosted cascade per\n"
      "                        cluster, which matching runs before the templates, and every\n"
      "                        template's score calibrated against the negatives (docs/DTT.md)\n"
      "  --clusters K          clusters per object for dtt-opt and --upgrade (default 12)\n"
      "  --upgrade MODEL       add cascades and calibrated scores to every object of an existing model\n"
      "                        (LINE-2D or DTT templates), written to --output or back to MODEL\n"
      "                        (atomically)\n"
      "  --negatives DIR       images and videos without the object, for dtt (repeatable; default\n"
      "                        %s)\n"
      "  --dtt-candidates K    candidate features per kept one, 1..8 (default 2)\n"
      "  --dtt-tune r          tune each template's feature count within --features +-r against the\n"
      "                        negatives' error (DTT-OPT's feature tuning; default 0 = off)\n"
      "  --cache DIR           where the negative pool is cached (default %s)\n"
      "Parameters of a new model (an existing model keeps its own):\n"
      "  --pyramid T0,T1,...   spreading size per pyramid level, 1 to 4 levels (default 4,8)\n"
      "  --weak-threshold G    gradient magnitude for an orientation (default 10)\n"
      "  --strong-threshold G  gradient magnitude for a feature (default 55)\n"
      "  --vote N              3x3 majority vote count, 1..9 (default 5)\n"
      "  --blur K              Gaussian blur kernel before gradients, 0 = none (default 5)\n"
      "Output:\n"
      "  --output MODEL        model file (written atomically)\n"
      "  --overwrite           replace MODEL instead of adding to it\n"
      "  -h, --help            this help\n\n"
      "Exit codes: 0 ok, 1 failure, 2 usage error.\n",
      dtt::learn::defaultNegativeFolder().c_str(), dtt::learn::defaultCacheFolder().c_str());
}

bool fileExists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0;
}



// --method dtt: the negative pool, backgrounds to paste positives on, and the refinement of each
// new template (docs/DTT.md).
struct DttMethod {
  dtt::learn::TemplateRefiner refiner;
  // dtt-opt: the coarsest level of each view, for the cascades; views arrive in template order.
  bool cascades = false;
  std::vector<dtt::learn::PositiveView> views;

  void refine(dtt::Template& t, const cv::Mat& view, const cv::Mat& mask, cv::Point origin0) {
    if (cascades) views.push_back(dtt::learn::positiveFromImage(t, view, origin0, refiner.params));
    refiner.refine(t, view, mask, origin0);
  }
  std::string summary() const {
    char b[128];
    std::snprintf(b, sizeof b, "; DTT refined %d of %d templates, %.1f ms each", refiner.refined, refiner.seen,
                  refiner.seen ? refiner.ms / refiner.seen : 0.0);
    return b;
  }
};

// Null for --method line2d; the pool (loaded from the cache or built, with a progress line) for
// dtt. `features` is the count to keep; the caller learns candidates() times as many.
std::unique_ptr<DttMethod> makeDtt(dtt::cli::Args& args, const dtt::Params& params, int features) {
  using namespace dtt;
  auto d = std::make_unique<DttMethod>();
  learn::TemplateRefiner& r = d->refiner;
  r.params = params;
  r.options.keep = features;
  r.options.tune = args.integer("dtt-tune", 0, 0, 4096) > 0;
  r.options.tuning.r = args.integer("dtt-tune", 0, 0, 4096);
  std::vector<std::string> sources = args.all("negatives");
  if (sources.empty()) sources.push_back(learn::defaultNegativeFolder());
  cli::Progress progress("negative pool");
  std::string note;
  r.pool = learn::cachedNegativePool(sources, params, learn::NegativeOptions(),
                                     args.get("cache", learn::defaultCacheFolder()), std::ref(progress), &note);
  progress.finish(std::to_string(r.pool.images()) + " images, " + std::to_string(r.pool.windows.size()) +
                  " windows (" + note + ")");
  r.backgrounds = learn::loadBackgrounds(sources);
  return d;
}

int writeModel(const dtt::Model& model, const std::string& output);

// The --method flags: false with `err` on a bad one.
bool methodArgs(dtt::cli::Args& args, bool& dtt, bool& cascades, int& candidates, std::string& err) {
  const std::string m = args.get("method", "line2d");
  if (m != "line2d" && m != "dtt" && m != "dtt-opt") {
    err = "--method must be line2d, dtt or dtt-opt";
    return false;
  }
  dtt = m != "line2d";
  cascades = m == "dtt-opt";
  candidates = args.integer("dtt-candidates", 2, 1, 8);
  for (const char* f : {"negatives", "dtt-candidates", "cache", "dtt-tune"})
    if (!dtt && args.has(f)) {
      err = std::string("--") + f + " applies to --method dtt and dtt-opt only";
      return false;
    }
  if (!cascades && args.has("clusters")) {
    err = "--clusters applies to --method dtt-opt and --upgrade only";
    return false;
  }
  return args.ok() || (err = args.error(), false);
}

// DTT-OPT for one object: clusters and cascades from its views (templates without one use their
// own features), with a progress line and the timings.
void addCascades(dtt::cli::Args& args, dtt::Model& model, int object_id, const dtt::learn::NegativePool& pool,
                 const std::vector<dtt::learn::PositiveView>& views) {
  using namespace dtt;
  learn::DttOptOptions o;
  o.cluster.clusters = args.integer("clusters", o.cluster.clusters, 1, 1000);
  cli::Progress progress("cascades " + model.objects[object_id].name);
  learn::CascadeStats st;
  auto cascades = learn::buildCascades(model, object_id, views, pool, o, &st,
                                       [&](const std::string& stage, int done, int total) {
                                         if (stage == "cascades") progress(done, total);
                                       });
  learn::setCascades(model, object_id, std::move(cascades));
  char b[256];
  std::snprintf(b, sizeof b,
                "%d templates in %d clusters, %.1f stages each, %.2f %% of the pool's windows pass, %.1f s "
                "(clustering %.1f s)",
                st.templates, st.clusters, st.mean_stages, 100 * st.negatives_passed, st.total_ms / 1000,
                st.cluster_ms / 1000);
  progress.finish(b);
}

// The per-template thresholds: every template of the model calibrated against the same pool (one
// reference for the whole model, so it is redone when an object is added).
void calibrate(dtt::Model& model, const dtt::learn::NegativePool& pool) {
  const dtt::learn::CalibrationStats c = dtt::learn::calibrateScores(model, pool);
  std::fprintf(stderr, "%s: calibrated the scores of %d templates: reference %.1f %% (clutter quantiles %.1f..%.1f), %.1f s\n",
               kTool, c.templates, c.reference, c.quantile_min, c.quantile_max, c.ms / 1000);
}

// --upgrade MODEL: cascades for every object of an existing model.
int upgradeModel(dtt::cli::Args& args) {
  using namespace dtt;
  for (const char* f : {"image", "mask", "box", "auto-mask", "mesh", "camera", "name", "method", "rotations", "scales",
                        "features", "dtt-candidates", "dtt-tune", "overwrite", "pyramid", "weak-threshold", "strong-threshold",
                        "vote", "blur"})
    if (args.has(f)) return cli::usageError(kTool, std::string("--") + f + " does not apply to --upgrade");
  args.integer("clusters", 12, 1, 1000);
  if (!args.ok()) return cli::usageError(kTool, args.error());
  const std::string in = args.get("upgrade"), output = args.get("output", in);
  try {
    Model model = loadModel(in);
    if (model.templates.empty()) {
      std::fprintf(stderr, "%s: %s: the model has no templates to build cascades on\n", kTool, in.c_str());
      return cli::kFailure;
    }
    std::vector<std::string> sources = args.all("negatives");
    if (sources.empty()) sources.push_back(learn::defaultNegativeFolder());
    cli::Progress progress("negative pool");
    std::string note;
    const learn::NegativePool pool = learn::cachedNegativePool(
        sources, model.params, learn::NegativeOptions(), args.get("cache", learn::defaultCacheFolder()),
        std::ref(progress), &note);
    progress.finish(std::to_string(pool.images()) + " images, " + std::to_string(pool.windows.size()) + " windows (" +
                    note + ")");
    for (size_t i = 0; i < model.objects.size(); ++i) addCascades(args, model, static_cast<int>(i), pool, {});
    calibrate(model, pool);
    return writeModel(model, output);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
}

// Saves the model (atomically) and says so; both training paths end here.
int writeModel(const dtt::Model& model, const std::string& output) {
  if (!model.calibration.empty()) {
    size_t plain = 0;
    for (const dtt::ScoreCalibration& c : model.calibration) plain += c.a == 1 && c.b == 0;
    if (plain)
      std::fprintf(stderr, "%s: note: %zu templates have no calibrated score yet (dtt-train --upgrade %s calibrates them)\n",
                   kTool, plain, output.c_str());
  }
  dtt::saveModel(model, output);
  std::fprintf(stderr, "%s: wrote %s (%zu objects, %zu templates)\n", kTool, output.c_str(), model.objects.size(),
               model.templates.size());
  return dtt::cli::kOk;
}

// Parameters of a new model from the flags (shared by the image and the mesh paths).
bool modelParams(dtt::cli::Args& args, dtt::Params& params, std::string& err) {
  if (args.has("pyramid") && !dtt::Params::parseSpreading(args.get("pyramid"), params.T)) {
    err = "--pyramid must be a comma list of integers, e.g. 4,8";
    return false;
  }
  params.weak_threshold = static_cast<float>(args.number("weak-threshold", params.weak_threshold, 0, 1e5));
  params.strong_threshold = static_cast<float>(args.number("strong-threshold", params.strong_threshold, 0, 1e5));
  params.vote_min = args.integer("vote", params.vote_min, 1, 9);
  params.blur_ksize = args.integer("blur", params.blur_ksize, 0, 31);
  if (!args.ok()) { err = args.error(); return false; }
  err = params.validate();
  return err.empty();
}

bool parsePair(const std::string& s, float& a, float& b) {
  char tail;
  return std::sscanf(s.c_str(), "%f:%f%c", &a, &b, &tail) == 2 && a <= b;
}

// --mesh: renders the sampled views of a mesh into posed templates.
int trainMesh(dtt::cli::Args& args) {
  using namespace dtt;
#ifndef DTT_HAVE_RENDER
  (void)args;
  std::fprintf(stderr, "%s: this build has no mesh support (Assimp or OSMesa were missing at build time)\n", kTool);
  return cli::kFailure;
#else
  for (const char* f : {"camera", "name", "output"})
    if (!args.has(f)) return cli::usageError(kTool, std::string("--") + f + " is required with --mesh");
  for (const char* f : {"image", "mask", "box", "auto-mask", "rotations", "scales", "min-difference"})
    if (args.has(f)) return cli::usageError(kTool, std::string("--") + f + " does not apply to --mesh");
  ViewSampling vs;
  vs.distances = {600};
  vs.subdivisions = args.integer("subdivisions", vs.subdivisions, 0, 6);
  if (args.has("elevation") && !parsePair(args.get("elevation"), vs.elevation_min, vs.elevation_max))
    return cli::usageError(kTool, "--elevation must be MIN:MAX in degrees with MIN <= MAX");
  if (args.has("azimuth") && !parsePair(args.get("azimuth"), vs.azimuth_min, vs.azimuth_max))
    return cli::usageError(kTool, "--azimuth must be MIN:MAX in degrees with MIN <= MAX");
  if (args.has("inplane") && !cli::parseRange(args.get("inplane"), vs.inplane))
    return cli::usageError(kTool, "--inplane must be MIN:MAX:STEP with MIN <= MAX and STEP > 0");
  if (args.has("distances") && !parseDistances(args.get("distances"), vs.distances))
    return cli::usageError(kTool, "--distances must be a comma list of positive millimetres, e.g. 400,600,900");
  FeatureParams fp;
  fp.num_features = args.integer("features", 63, 8, 8192);
  Params params;
  std::string err;
  if (!modelParams(args, params, err)) return cli::usageError(kTool, err);
  if (const std::string e = vs.validate(); !e.empty()) return cli::usageError(kTool, e);
  bool use_dtt = false, cascades = false;
  int candidates = 1;
  if (!methodArgs(args, use_dtt, cascades, candidates, err)) return cli::usageError(kTool, err);

  const std::string mesh_path = args.get("mesh"), output = args.get("output");
  try {
    const Camera camera = loadCamera(args.get("camera"));
    const Mesh mesh = loadMesh(mesh_path);
    Model model;
    if (fileExists(output) && !args.has("overwrite")) {
      model = loadModel(output);
      std::fprintf(stderr, "%s: adding to %s (%zu objects, %zu templates)\n", kTool, output.c_str(),
                   model.objects.size(), model.templates.size());
    } else {
      model.params = params;
    }
    const int object_id = model.addObject(args.get("name"), mesh_path);
    std::fprintf(stderr, "%s: %s: %zu triangles, radius %.1f mm, %s; %zu views\n", kTool, mesh_path.c_str(),
                 mesh.triangles(), mesh.radius(), mesh.hasColours() ? "vertex colours" : "no colours (grey)",
                 sampleViews(vs).size());
    const std::unique_ptr<DttMethod> dtt = use_dtt ? makeDtt(args, model.params, fp.num_features) : nullptr;
    if (dtt) fp.num_features *= candidates;
    if (dtt) dtt->cascades = cascades;
    const auto t0 = std::chrono::steady_clock::now();
    cli::Progress progress("training " + args.get("name"));
    const MeshTrainStats st = trainFromMesh(model, object_id, mesh, camera, vs, fp, std::ref(progress),
                                            [&](const TrainingView& v) {
                                              if (!dtt || !v.tpl) return;
                                              Template& t = model.templates[v.tpl->id];
                                              const cv::Point origin0(
                                                  static_cast<int>(std::lround(v.projection.x - t.anchor.x)),
                                                  static_cast<int>(std::lround(v.projection.y - t.anchor.y)));
                                              dtt->refine(t, v.image.colour, v.image.mask, origin0);
                                              if (cascades) dtt->views.back().template_id = t.id;
                                            });
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char summary[256];
    std::snprintf(summary, sizeof summary, "%d views, %d templates kept, %d too weak, %.2f s (render %.2f s, features %.2f s)",
                  st.views, st.kept, st.rejected_weak, secs, st.render_ms / 1000, st.template_ms / 1000);
    progress.finish(summary + (dtt ? dtt->summary() : std::string()));
    if (st.kept == 0) {
      std::fprintf(stderr, "%s: no template could be learnt from %s\n", kTool, mesh_path.c_str());
      return cli::kFailure;
    }
    if (cascades) {
      addCascades(args, model, object_id, dtt->refiner.pool, dtt->views);
      calibrate(model, dtt->refiner.pool);
    }
    return writeModel(model, output);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
#endif
}

}  // namespace

int main(int argc, char** argv) {
  // Our own messages name the file and the problem; OpenCV\'s warnings would only repeat them.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  using namespace dtt;
  cli::Args args(argc, argv,
                 {"image", "mask", "box", "name", "rotations", "scales", "features", "output", "min-difference",
                  "pyramid", "weak-threshold", "strong-threshold", "vote", "blur", "mesh", "camera", "subdivisions",
                  "elevation", "azimuth", "inplane", "distances", "method", "negatives", "dtt-candidates", "cache",
                  "clusters", "upgrade", "dtt-tune"},
                 {"auto-mask", "overwrite", "help"});
  if (args.has("help")) { help(); return cli::kOk; }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (!args.positional().empty()) return cli::usageError(kTool, "unexpected argument '" + args.positional()[0] + "'");
  if (args.has("upgrade")) return upgradeModel(args);
  if (args.has("mesh")) return trainMesh(args);
  for (const char* f : {"image", "name", "output"})
    if (!args.has(f)) return cli::usageError(kTool, std::string("--") + f + " is required");
  if (args.has("mask") && (args.has("auto-mask") || args.has("box")))
    return cli::usageError(kTool, "--mask excludes --auto-mask and --box");
  if (!args.has("mask") && !args.has("auto-mask") && !args.has("box"))
    return cli::usageError(kTool, "give --mask, --auto-mask or --box");
  cv::Rect box;
  if (args.has("box")) {
    int x, y, w, h;
    char tail;
    if (std::sscanf(args.get("box").c_str(), "%d,%d,%d,%d%c", &x, &y, &w, &h, &tail) != 4 || w <= 0 || h <= 0 || x < 0 ||
        y < 0)
      return cli::usageError(kTool, "--box must be X,Y,W,H with W, H > 0 and X, Y >= 0");
    box = cv::Rect(x, y, w, h);
  }

  TrainOptions opt;
  if (args.has("rotations") && !cli::parseRange(args.get("rotations"), opt.rotations))
    return cli::usageError(kTool, "--rotations must be MIN:MAX:STEP with MIN <= MAX and STEP > 0");
  if (args.has("scales") && !cli::parseRange(args.get("scales"), opt.scales))
    return cli::usageError(kTool, "--scales must be MIN:MAX:STEP with MIN <= MAX and STEP > 0");
  if (opt.scales.min <= 0) return cli::usageError(kTool, "--scales must be positive");
  opt.features.num_features = args.integer("features", 63, 8, 8192);
  opt.min_difference = static_cast<float>(args.number("min-difference", 6, 0, 100));
  Params params;
  if (args.has("pyramid") && !Params::parseSpreading(args.get("pyramid"), params.T))
    return cli::usageError(kTool, "--pyramid must be a comma list of integers, e.g. 4,8");
  params.weak_threshold = static_cast<float>(args.number("weak-threshold", params.weak_threshold, 0, 1e5));
  params.strong_threshold = static_cast<float>(args.number("strong-threshold", params.strong_threshold, 0, 1e5));
  params.vote_min = args.integer("vote", params.vote_min, 1, 9);
  params.blur_ksize = args.integer("blur", params.blur_ksize, 0, 31);
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (const std::string e = params.validate(); !e.empty()) return cli::usageError(kTool, e);
  bool use_dtt = false, cascades = false;
  int candidates = 1;
  std::string method_err;
  if (!methodArgs(args, use_dtt, cascades, candidates, method_err)) return cli::usageError(kTool, method_err);

  const std::string image_path = args.get("image"), output = args.get("output");
  try {
    cv::Mat image = cv::imread(image_path, cv::IMREAD_UNCHANGED);
    if (image.empty()) {
      std::fprintf(stderr, "%s: %s: cannot read the image (missing or not an image)\n", kTool, image_path.c_str());
      return cli::kFailure;
    }
    if (image.depth() != CV_8U) image.convertTo(image, CV_8U, 1.0 / 256);
    cv::Mat mask;
    if (args.has("mask")) {
      const std::string mp = args.get("mask");
      mask = cv::imread(mp, cv::IMREAD_GRAYSCALE);
      if (mask.empty()) {
        std::fprintf(stderr, "%s: %s: cannot read the mask\n", kTool, mp.c_str());
        return cli::kFailure;
      }
      if (mask.size() != image.size()) {
        std::fprintf(stderr, "%s: %s: mask is %dx%d but the image is %dx%d\n", kTool, mp.c_str(), mask.cols,
                     mask.rows, image.cols, image.rows);
        return cli::kFailure;
      }
    } else {
      if (box.area() > 0 && (box & cv::Rect(0, 0, image.cols, image.rows)) != box) {
        std::fprintf(stderr, "%s: --box %s lies outside the %dx%d image %s\n", kTool, args.get("box").c_str(),
                     image.cols, image.rows, image_path.c_str());
        return cli::kFailure;
      }
      const cv::Rect roi = box.area() > 0 ? box : cv::Rect(0, 0, image.cols, image.rows);
      mask = cv::Mat::zeros(image.size(), CV_8U);
      if (!args.has("auto-mask")) {
        mask(roi).setTo(255);
      } else if (image.channels() == 4 && [&] {
                   // An alpha that is the same everywhere says nothing about the object.
                   cv::Mat alpha;
                   cv::extractChannel(image(roi), alpha, 3);
                   double lo = 0, hi = 0;
                   cv::minMaxLoc(alpha, &lo, &hi);
                   if (lo == hi) return false;
                   mask(roi).setTo(255, alpha > 127);
                   return true;
                 }()) {
      } else {
        autoMask(image(roi)).copyTo(mask(roi));
      }
    }
    if (cv::countNonZero(mask) == 0) {
      std::fprintf(stderr, "%s: %s: the object mask is empty\n", kTool, image_path.c_str());
      return cli::kFailure;
    }

    Model model;
    const bool append = fileExists(output) && !args.has("overwrite");
    if (append) {
      model = loadModel(output);
      std::fprintf(stderr, "%s: adding to %s (%zu objects, %zu templates)\n", kTool, output.c_str(),
                   model.objects.size(), model.templates.size());
    } else {
      model.params = params;
    }
    const int object_id = model.addObject(args.get("name"), image_path);
    const std::unique_ptr<DttMethod> dtt = use_dtt ? makeDtt(args, model.params, opt.features.num_features) : nullptr;
    const size_t first_new = model.templates.size();
    if (dtt) {
      dtt->cascades = cascades;
      opt.features.num_features *= candidates;
      opt.refine = [&](Template& t, const cv::Mat& view, const cv::Mat& vmask, cv::Point origin0) {
        dtt->refine(t, view, vmask, origin0);
      };
    }
    const auto t0 = std::chrono::steady_clock::now();
    cli::Progress progress("training " + args.get("name"));
    const TrainStats st = trainFromImage(model, object_id, image, mask, opt, std::ref(progress));
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char summary[256];
    std::snprintf(summary, sizeof summary, "%d views, %d templates kept, %d too similar, %d too weak, %.2f s",
                  st.generated, st.kept, st.rejected_similar, st.rejected_weak, secs);
    progress.finish(summary + (dtt ? dtt->summary() : std::string()));
    if (st.kept == 0) {
      std::fprintf(stderr, "%s: no template could be learnt (too few strong gradients in the object)\n", kTool);
      return cli::kFailure;
    }
    if (cascades) {
      // The refinement sees each kept view just before its template is added, in order.
      for (size_t i = 0; i < dtt->views.size() && first_new + i < model.templates.size(); ++i)
        dtt->views[i].template_id = static_cast<int>(first_new + i);
      addCascades(args, model, object_id, dtt->refiner.pool, dtt->views);
      calibrate(model, dtt->refiner.pool);
    }
    return writeModel(model, output);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
}
