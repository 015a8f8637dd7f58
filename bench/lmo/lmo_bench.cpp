// LM-O benchmark: learns the 8 LM-O objects from their meshes, detects them in every frame of
// test/000002 with our engine and with cv::linemod on the very same rendered views, and scores
// both with dtt-eval against bbox_visib.
#include "cli.hpp"
#include "linemod_engine.hpp"

#include "dtt/camera_io.hpp"
#include "dtt/detection_json.hpp"
#include "dtt/learn/calibration.hpp"
#include "dtt/learn/dtt_opt.hpp"
#include "dtt/learn/dtt_train.hpp"
#include "dtt/learn/view_positives.hpp"
#include "dtt/matcher.hpp"
#include "dtt/mesh_train.hpp"
#include "dtt/nms.hpp"
#include "dtt/pose_refine.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/verify.hpp"

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <functional>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numeric>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const char* kTool = "lmo-bench";

// The LM-O objects (BOP ids) under the names dtt-eval gives them.
const std::array<std::pair<int, const char*>, 8> kObjects = {{{1, "ape"}, {5, "can"}, {6, "cat"}, {8, "driller"},
                                                              {9, "duck"}, {10, "eggbox"}, {11, "glue"},
                                                              {12, "holepuncher"}}};

struct Settings {
  dtt::ViewSampling views;
  dtt::FeatureParams features;
  // Both engines. With LINE-2D's cosine table clutter scores high: at 75 both engines spend
  // seconds a frame on it for the same AP as at 85 (BENCHMARKS.md).
  float threshold = 85;
  dtt::NmsOptions nms;  // the shared defaults (dtt/defaults.hpp): per object, IoU 0.4
  int per_object = 5;          // detections kept per object and frame after NMS
  int frames = 0;              // 0 = all
  int threads = 0;             // "all threads" (0 = hardware)
  bool linemod = true;
  int linemod_timing_frames = 10;
  float color_check = 0.8f;    // our engine's colour check: minimum agreement (0 = off)
  // Our engine's spreading per pyramid level; a third, quarter-resolution level prunes clutter
  // cheaper than two (BENCHMARKS.md). cv::linemod keeps getDefaultLINE's 5,8.
  std::vector<int> pyramid = {5, 8, 8};
  float coarse_threshold = -1;  // our engine's coarse gate (negative: automatic, 50 + threshold/2)
  int cascade_best = 0;         // DTT-OPT: members a passing window sends on (0 = all)
  // DTT (docs/DTT.md): our templates learnt with dtt_candidates times the features, then the
  // feature SVM keeps `features` of them against the negative pool.
  bool dtt = false;
  int dtt_candidates = 2;
  // DTT-OPT (docs/DTT.md): cascades per cluster on the same templates; the run then scores the
  // templates matched exhaustively and through the cascades, frame by frame in turns.
  bool dtt_opt = false;
  int clusters = 12;
  bool calibrate = false;
  std::vector<std::string> verify;  // object ranker descriptors: also score our engines verified by each (dtt/verify.hpp)
  double verify_weight = dtt::VerifyOptions().weight;
  std::vector<double> verify_sweep;  // more weights, for the last of our engines only (NAME+verify@W)
  bool refine_pose = false;    // also score our detections with 6D-refined poses (render/pose_refine.hpp)
  int pose_starts = 5;         // starts per detection: its template's pose and its suppressed neighbours'
  double pose_separation = 0;  // degrees between the starts' rotations at least
  double calibration_quantile = dtt::learn::CalibrationOptions().quantile;
  int calibration_windows = dtt::learn::CalibrationOptions().windows;
  int dtt_tune = 0;  // DTT-OPT's feature tuning: counts within features +- this (0 = off)  // calibrated scores (learn/calibration.hpp) for our engines
  std::string negatives = dtt::learn::defaultNegativeFolder();
};

struct Frame {
  std::string path;
  cv::Mat image;
};

struct EngineRun {
  std::string name;
  std::vector<std::vector<dtt::Match>> detections;  // per frame, from the one-thread pass
  double ms_1 = 0, ms_all = 0;                       // mean per frame
  int templates = 0;
  double train_s = 0;
  std::vector<std::vector<dtt::Pose>> poses;  // per detection when refined, else estimatePose's
  std::vector<double> frame_ms;                // the one-thread pass, per frame
};

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

void help() {
  std::printf(
      "Usage: lmo-bench [--data DIR] [--out DIR] [options]\n"
      "Trains the 8 LM-O objects from DIR/lmo/models, detects them in every DIR/lmo/test/000002/rgb frame\n"
      "with our engine and with cv::linemod on the same rendered views, scores both with dtt-eval and\n"
      "writes OUT/summary.json and OUT/summary.md.\n\n"
      "  --data DIR            data root (default $DTT_DATA, else ../shared/data)\n"
      "  --out DIR             output folder (default bench-lmo-out)\n"
      "  --eval PATH           dtt-eval program (default the one of this build)\n"
      "  --subdivisions N      view sphere icosahedron subdivisions (default 2)\n"
      "  --elevation MIN:MAX   (default 0:90)\n"
      "  --inplane MIN:MAX:STEP  (default -30:30:15)\n"
      "  --distances D1,D2,..  mm (default 560,740,980,1300: 480-1500 mm within +-15%% scale)\n"
      "  --pyramid T0,T1,..    our engine's spreading per pyramid level (default 5,8,8)\n"
      "  --dtt                 DTT for our engine: learn twice the features, keep --features of them by\n"
      "                        the feature SVM against negatives (docs/DTT.md); plain LINE-2D templates\n"
      "                        of the same renderings are matched beside them (engine line2d)\n"
      "  --dtt-opt             DTT-OPT: cascades per cluster of each object's templates and calibrated\n"
      "                        scores (on the DTT templates with --dtt, else on the LINE-2D ones);\n"
      "                        scores the exhaustive and the DTT-OPT matching of the same templates\n"
      "  --clusters K          clusters per object for --dtt-opt (default 12)\n"
      "  --dtt-tune r          with --dtt: tune each template's feature count within --features +-r\n"
      "  --calibrate           calibrated scores for our exhaustive engine too (dtt-opt always has them)\n"
      "  --verify RANKER[,R2..] also score each of our engines with its detections verified by the object\n"
      "                        ranker RANKER (e.g. models/rank/lmo-rank-48.json): engines NAME+verify; each\n"
      "                        further ranker R gives engines NAME+verify:STEM (R's file name, no .json);\n"
      "                        timed on one thread in turns with the matching, frame by frame, with the\n"
      "                        median per-frame ratio against line2d in summary.json\n"
      "  --verify-weight W     score points per nat of the ranker's probability (default the library's)\n"
      "  --verify-sweep W1,W2  also score the last of our engines verified (first ranker) at these weights\n"
      "  --refine-pose         also score our detections with their 6D poses refined on the frame's edges\n"
      "                        (engine line2d+pose)\n"
      "  --pose-starts N       starts per detection: its template's pose and its NMS-suppressed\n"
      "                        neighbours' at the same place (default 5)\n"
      "  --pose-separation DEG  the starts' rotations differ by at least DEG (default 0)\n"
      "  --calibration-quantile Q  the clutter quantile calibration equalises (default the library's)\n"
      "  --calibration-windows N   pool windows per template for it (default the library's)\n"
      "  --negatives DIR       the negative images and videos for --dtt, --dtt-opt (default: opencv-doc's)\n"
      "  --cascade-best K      DTT-OPT: per window that passes a cascade, only the K members that\n"
      "                        score best there go on to the finer levels (default 0: all)\n"
      "  --coarse-threshold PCT  our engine's gate on the coarser levels (default automatic,\n"
      "                        50 + threshold/2, cv::linemod's mapping); higher is faster\n"
      "  --features N          features per template of our engine (default 63; linemod keeps its 63)\n"
      "  --threshold PCT       detection threshold of both engines (default 85)\n"
      "  --nms IOU             NMS overlap (default 0.4)\n"
      "  --nms-mode MODE       per-object | across-objects | largest-wins (default per-object)\n"
      "  --per-object K        detections kept per object and frame (default 5)\n"
      "  --frames N            only the first N frames (default all)\n"
      "  --threads N           the 'all threads' setting (default: all cores)\n"
      "  --linemod-timing-frames N  frames of linemod's all-threads timing pass (default 10; it is\n"
      "                        single-threaded, this pass only shows it)\n"
      "  --color-check MIN     our engine's colour check: drop matches whose colour agrees at\n"
      "                        fewer than MIN (0..1) of the template's samples (default 0.8; 0 = off;\n"
      "                        cv::linemod's LINE-2D has no colour check)\n"
      "  --no-linemod          skip cv::linemod\n");
}

std::string defaultData() {
  const char* e = std::getenv("DTT_DATA");
  if (e && *e) return e;
  return (fs::path("..") / "shared" / "data").string();
}

std::vector<Frame> loadFrames(const fs::path& rgb, int limit) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(rgb))
    if (e.is_regular_file() && (e.path().extension() == ".png" || e.path().extension() == ".jpg"))
      names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  if (limit > 0 && static_cast<int>(names.size()) > limit) names.resize(limit);
  std::vector<Frame> frames;
  for (const std::string& n : names) {
    cv::Mat img = cv::imread(n, cv::IMREAD_COLOR);
    if (img.empty()) throw std::runtime_error(n + ": cannot read the image");
    frames.push_back({n, img});
  }
  return frames;
}

// NMS and the per-object cap (the library's, as dttnms max-per-object), the same for both engines.
std::vector<dtt::Match> postprocess(const std::vector<dtt::Match>& raw, const Settings& s) {
  dtt::NmsOptions o = s.nms;
  o.max_per_object = s.per_object;
  return dtt::nms(raw, o);
}

void writeDetections(const fs::path& file, const std::vector<Frame>& frames, const EngineRun& run,
                     const dtt::Model& model) {
  std::ofstream o(file);
  for (size_t i = 0; i < frames.size(); ++i) {
    nlohmann::json line = {{"image", frames[i].path}, {"width", frames[i].image.cols}, {"height", frames[i].image.rows}};
    nlohmann::json arr = nlohmann::json::array();
    for (size_t k = 0; k < run.detections[i].size(); ++k) {
      const dtt::Match& m = run.detections[i][k];
      const dtt::Pose pose = run.poses.empty() ? dtt::estimatePose(model, m) : run.poses[i][k];
      arr.push_back(dtt::detectionToJson(model, m, &pose));
    }
    line["detections"] = arr;
    o << line.dump() << '\n';
  }
  if (!o) throw std::runtime_error(file.string() + ": cannot write the detections");
}

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs dtt-eval and returns its JSON summary line.
nlohmann::json score(const std::string& eval, const fs::path& gt, const fs::path& dets, const fs::path& out,
                     double difficult_below) {
  std::string cmd = shellQuote(eval) + " --gt " + shellQuote(gt.string()) + " --detections " +
                    shellQuote(dets.string()) + " --out " + shellQuote(out.string());
  if (difficult_below > 0) cmd += " --difficult-below " + std::to_string(difficult_below);
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + eval);
  std::string text;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  const int rc = ::pclose(p);
  if (rc != 0) throw std::runtime_error("dtt-eval failed (" + cmd + ")");
  // The summary is the last line that holds a JSON object.
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  const size_t nl = text.rfind('\n');
  const std::string last = nl == std::string::npos ? text : text.substr(nl + 1);
  try {
    return nlohmann::json::parse(last);
  } catch (const std::exception&) {
    throw std::runtime_error("dtt-eval printed no JSON summary (" + cmd + ")");
  }
}

double num(const nlohmann::json& j, const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN; }

std::string cell(double v, int prec = 3) {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  cli::Args args(argc, argv,
                 {"data", "out", "eval", "subdivisions", "elevation", "inplane", "distances", "features", "threshold",
                  "nms", "nms-mode", "per-object", "frames", "threads", "linemod-timing-frames", "color-check", "pyramid", "coarse-threshold", "cascade-best", "negatives", "clusters", "dtt-tune", "calibration-quantile",
                  "calibration-windows", "pose-starts", "pose-separation", "verify", "verify-weight", "verify-sweep"},
                 {"no-linemod", "dtt", "dtt-opt", "calibrate", "refine-pose", "help"});
  if (args.has("help")) { help(); return 0; }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  Settings s;
  s.views.subdivisions = args.integer("subdivisions", 2, 0, 5);
  s.views.inplane = {-30, 30, 15};
  s.views.distances = {560, 740, 980, 1300};
  if (args.has("elevation") &&
      std::sscanf(args.get("elevation").c_str(), "%f:%f", &s.views.elevation_min, &s.views.elevation_max) != 2)
    return cli::usageError(kTool, "--elevation must be MIN:MAX");
  if (args.has("inplane") && !cli::parseRange(args.get("inplane"), s.views.inplane))
    return cli::usageError(kTool, "--inplane must be MIN:MAX:STEP");
  if (args.has("distances") && !parseDistances(args.get("distances"), s.views.distances))
    return cli::usageError(kTool, "--distances must be a comma list of millimetres");
  s.features.num_features = args.integer("features", s.features.num_features, 8, 8192);
  if (args.has("nms-mode") && !parseNmsMode(args.get("nms-mode"), s.nms.mode))
    return cli::usageError(kTool, "--nms-mode must be per-object, across-objects or largest-wins");
  s.threshold = static_cast<float>(args.number("threshold", s.threshold, 1, 100));
  s.nms.iou = static_cast<float>(args.number("nms", s.nms.iou, 0, 1));
  s.per_object = args.integer("per-object", s.per_object, 1, 1000);
  s.frames = args.integer("frames", 0, 0, 1000000);
  s.threads = args.integer("threads", static_cast<int>(std::max(1u, std::thread::hardware_concurrency())), 1, 256);
  s.linemod = !args.has("no-linemod");
  s.color_check = static_cast<float>(args.number("color-check", s.color_check, 0, 1));
  s.coarse_threshold = static_cast<float>(args.number("coarse-threshold", s.coarse_threshold, -1, 100));
  s.cascade_best = args.integer("cascade-best", s.cascade_best, 0, 64);
  s.dtt = args.has("dtt");
  s.dtt_opt = args.has("dtt-opt");
  s.calibrate = args.has("calibrate");
  s.refine_pose = args.has("refine-pose");
  if (args.has("verify")) {
    std::stringstream ss(args.get("verify"));
    std::string r;
    while (std::getline(ss, r, ','))
      if (!r.empty()) s.verify.push_back(r);
    if (s.verify.empty()) return cli::usageError(kTool, "--verify takes ranker descriptors joined by commas");
    // Engines are named after the file names (NAME+verify:STEM): two alike would overwrite each other.
    for (size_t i = 1; i < s.verify.size(); ++i)
      for (size_t j = 1; j < i; ++j)
        if (fs::path(s.verify[i]).stem() == fs::path(s.verify[j]).stem())
          return cli::usageError(kTool, "--verify: " + s.verify[j] + " and " + s.verify[i] +
                                            " have the same file name, and their engines would share a name");
  }
  s.verify_weight = args.number("verify-weight", s.verify_weight, 0, 100);
  if (args.has("verify-sweep")) {
    std::stringstream ss(args.get("verify-sweep"));
    std::string w;
    while (std::getline(ss, w, ',')) {
      char* end = nullptr;
      const double v = std::strtod(w.c_str(), &end);
      if (w.empty() || *end || !(v >= 0 && v <= 100))
        return cli::usageError(kTool, "--verify-sweep takes weights 0..100 joined by commas");
      s.verify_sweep.push_back(v);
    }
  }
  if ((args.has("verify-weight") || args.has("verify-sweep")) && !args.has("verify"))
    return cli::usageError(kTool, "--verify-weight and --verify-sweep need --verify RANKER");
  s.pose_starts = args.integer("pose-starts", s.pose_starts, 1, 100);
  s.pose_separation = args.number("pose-separation", s.pose_separation, 0, 180);
  s.dtt_tune = args.integer("dtt-tune", 0, 0, 4096);
  s.calibration_quantile = args.number("calibration-quantile", s.calibration_quantile, 0.5, 0.9999);
  s.calibration_windows = args.integer("calibration-windows", s.calibration_windows, 100, 1000000);
  s.clusters = args.integer("clusters", s.clusters, 1, 1000);
  s.negatives = args.get("negatives", s.negatives);
  if (args.has("pyramid") && !Params::parseSpreading(args.get("pyramid"), s.pyramid))
    return cli::usageError(kTool, "--pyramid must be a comma list of integers, e.g. 5,8,8");
  s.linemod_timing_frames = args.integer("linemod-timing-frames", s.linemod_timing_frames, 1, 1000000);
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (const std::string e = s.views.validate(); !e.empty()) return cli::usageError(kTool, e);

  const fs::path data = args.get("data", defaultData());
  const fs::path lmo = data / "lmo";
  const fs::path scene = lmo / "test" / "000002";
  const fs::path out = args.get("out", "bench-lmo-out");
  const std::string eval = args.get("eval", DTT_EVAL_BIN);
  if (!fs::is_directory(scene / "rgb") || !fs::is_directory(lmo / "models")) {
    std::fprintf(stderr, "%s: no LM-O data: looked for %s and %s (give --data DIR or set DTT_DATA)\n", kTool,
                 (scene / "rgb").c_str(), (lmo / "models").c_str());
    return 1;
  }
  if (!fs::exists(eval)) {
    std::fprintf(stderr, "%s: dtt-eval not found at %s (give --eval PATH)\n", kTool, eval.c_str());
    return 1;
  }
  try {
    const auto t_start = Clock::now();
    fs::create_directories(out / "linemod");
    const Camera camera = loadCamera((lmo / "camera.json").string());
    const std::vector<Frame> frames = loadFrames(scene / "rgb", s.frames);
    if (frames.empty()) throw std::runtime_error((scene / "rgb").string() + ": no frames");
    std::fprintf(stderr, "%s: %zu frames, %zu views per object\n", kTool, frames.size(), sampleViews(s.views).size());

    // Training: one rendering per view feeds both engines.
    auto model = std::make_shared<Model>();
    model->params.T = s.pyramid;
    if (const std::string e = model->params.validate(); !e.empty()) return cli::usageError(kTool, "--pyramid: " + e);
    lmo::LinemodEngine lm;
    double lm_train_ms = 0;
    // DTT: the negative pool (cached beside the results) and backgrounds to paste positives on.
    learn::NegativePool pool;
    std::vector<cv::Mat> backgrounds;
    learn::DttOptions dtt_opt;
    dtt_opt.keep = s.features.num_features;
    dtt_opt.tune = s.dtt_tune > 0;
    dtt_opt.tuning.r = s.dtt_tune;
    FeatureParams features = s.features;
    // With --dtt, plain LINE-2D templates of the very same renderings, matched beside the DTT ones,
    // so that one run scores line2d, dtt, dtt-opt and linemod.
    std::shared_ptr<Model> plain;
    if (s.dtt) {
      plain = std::make_shared<Model>();
      plain->params = model->params;
    }
    if (s.dtt || s.dtt_opt || s.calibrate) {
      std::string note;
      pool = learn::cachedNegativePool({s.negatives}, model->params, learn::NegativeOptions(),
                                       (out / "cache").string(), nullptr, &note);
      std::fprintf(stderr, "%s: negative pool: %zu images, %zu windows (%s)\n", kTool, pool.images(),
                   pool.windows.size(), note.c_str());
    }
    if (s.dtt) {
      for (const std::string& f : learn::listNegativeSources({s.negatives})) {
        const cv::Mat b = cv::imread(f, cv::IMREAD_COLOR);
        if (b.cols >= 512 && b.rows >= 480) backgrounds.push_back(b);
      }
      features.num_features *= s.dtt_candidates;
    }
    std::vector<learn::PositiveView> views;  // DTT-OPT: the coarsest level of each view
    learn::DttOptOptions opt_options;
    opt_options.cluster.clusters = s.clusters;
    double cascade_ms = 0;
    double dtt_ms = 0;
    // DTT refines the views' templates in batches, in parallel (the renderer is one context).
    struct PendingView {
      int id;
      cv::Mat colour, mask;
      cv::Point origin0;
    };
    std::vector<PendingView> pending;
    auto refinePending = [&] {
      const auto d0 = Clock::now();
      tbb::parallel_for(size_t(0), pending.size(), [&](size_t k) {
        const PendingView& p = pending[k];
        Template& t = model->templates[p.id];
        const auto pos = learn::viewPositives(t, p.colour, p.mask, p.origin0, model->params, backgrounds);
        learn::dttRefineTemplate(t, pos, pool, model->params, dtt_opt);
      });
      dtt_ms += msSince(d0);
      pending.clear();
    };
    const auto t_train = Clock::now();
    std::vector<Mesh> meshes;  // by object id
    for (const auto& object : kObjects) {
      // Plain variables: C++17 lambdas cannot capture structured bindings (clang refuses).
      const int bop_id = object.first;
      const char* const name = object.second;
      char file[64];
      std::snprintf(file, sizeof file, "obj_%06d.ply", bop_id);
      const Mesh mesh = loadMesh((lmo / "models" / file).string());
      meshes.push_back(mesh);
      const int id = model->addObject(name, (lmo / "models" / file).string());
      lm.model().addObject(name, (lmo / "models" / file).string());
      if (plain) plain->addObject(name, (lmo / "models" / file).string());
      int lm_kept = 0;
      const auto t0 = Clock::now();
      const MeshTrainStats st = trainFromMesh(
          *model, id, mesh, camera, s.views, features, nullptr, [&](const TrainingView& v) {
            if (s.dtt_opt && v.tpl) {
              const Template& t = *v.tpl;
              const cv::Point o0(static_cast<int>(std::lround(v.projection.x - t.anchor.x)),
                                 static_cast<int>(std::lround(v.projection.y - t.anchor.y)));
              views.push_back(learn::positiveFromImage(t, v.image.colour, o0, model->params));
            }
            if (s.dtt && v.tpl) {
              const Template& t = *v.tpl;
              // the plain LINE-2D template of the same rendering, for the side-by-side model
              if (auto p = meshViewTemplate(v.image, v.view, v.projection, id, plain->params, s.features))
                plain->addTemplate(std::move(*p));
              pending.push_back({v.tpl->id, v.image.colour.clone(), v.image.mask.clone(),
                                 cv::Point(static_cast<int>(std::lround(v.projection.x - t.anchor.x)),
                                           static_cast<int>(std::lround(v.projection.y - t.anchor.y)))});
              if (pending.size() == 64) refinePending();
            }
            if (!s.linemod) return;
            const auto l0 = Clock::now();
            lm_kept += lm.addView(v, id, name);
            lm_train_ms += msSince(l0);
          });
      refinePending();
      std::fprintf(stderr, "%s: %-12s %5d views: ours %5d templates, linemod %5d (%.1f s; render %.1f s)\n", kTool, name,
                   st.views, st.kept, lm_kept, msSince(t0) / 1000, st.render_ms / 1000);
      if (s.dtt_opt) {
        learn::CascadeStats cs;
        auto cascades = learn::buildCascades(*model, id, views, pool, opt_options, &cs);
        learn::setCascades(*model, id, std::move(cascades));
        views.clear();
        cascade_ms += cs.total_ms;
        std::fprintf(stderr,
                     "%s: %-12s cascades: %d clusters, %.1f stages, pool windows passing %.4f, bags lost %d "
                     "(%.1f s: clustering %.1f s)\n",
                     kTool, name, cs.clusters, cs.mean_stages, cs.negatives_passed, cs.positive_bags_lost,
                     cs.total_ms / 1000, cs.cluster_ms / 1000);
      }
    }
    lm.model().camera = model->camera;
    if (plain) plain->camera = model->camera;
    const double train_s = msSince(t_train) / 1000;
    if (s.dtt)
      std::fprintf(stderr, "%s: DTT: %.1f ms wall per template (positives and feature SVM, all threads)\n", kTool,
                   dtt_ms / std::max<size_t>(1, model->templates.size()));
    if (s.calibrate || s.dtt_opt) {  // DTT-OPT's per-template thresholds
      learn::CalibrationOptions co;
      co.quantile = s.calibration_quantile;
      co.windows = s.calibration_windows;
      for (Model* m : {model.get(), s.calibrate ? plain.get() : nullptr}) {
        if (!m) continue;
        const learn::CalibrationStats cs = learn::calibrateScores(*m, pool, co);
        std::fprintf(stderr, "%s: calibration%s: %d templates, reference quantile %.1f %% (%.1f..%.1f), %.1f s\n",
                     kTool, m == plain.get() ? " (line2d)" : "", cs.templates, cs.reference, cs.quantile_min,
                     cs.quantile_max, cs.ms / 1000);
      }
    }
    saveModel(*model, (out / "lmo.dttm").string());

    // One-thread pass, frame by frame in turns (ours, then cv::linemod), so the machine's noise
    // hits both alike; these detections are scored. Then the all-threads passes.
    EngineRun ours{s.dtt ? "dtt" : "line2d", {}, 0, 0, static_cast<int>(model->templates.size()),
                   train_s - lm_train_ms / 1000 - cascade_ms / 1000, {}, {}};
    EngineRun cascade{"dtt-opt", {}, 0, 0, static_cast<int>(model->templates.size()), train_s - lm_train_ms / 1000, {}, {}};
    std::vector<double> cascade_ratios;
    MatchTimings cascade_counts;
    std::vector<std::vector<Match>> cascade_only;  // cascades without the calibration, per frame
    double cascade_only_ms = 0;
    EngineRun theirs{"linemod", {}, 0, 0, lm.templates(), lm_train_ms / 1000, {}, {}};
    // Its training time is not told apart from the DTT templates' (same renderings): 0.
    EngineRun base{"line2d", {}, 0, 0, plain ? static_cast<int>(plain->templates.size()) : 0, 0, {}, {}};
    const Matcher matcher(model);
    const std::unique_ptr<Matcher> plain_matcher = plain ? std::make_unique<Matcher>(plain) : nullptr;
    PyramidBuilder builder(model->params);
    builder.setColorMaps(s.color_check > 0);
    MatchOptions opt;
    opt.threshold = s.threshold;
    opt.color_check = s.color_check;
    opt.coarse_threshold = s.coarse_threshold;
    opt.method = MatchMethod::Exhaustive;
    opt.calibrated = s.calibrate;
    auto ourFrame = [&](const Frame& f) { return postprocess(matcher.match(*builder.build(f.image), opt), s); };
    auto baseFrame = [&](const Frame& f) { return postprocess(plain_matcher->match(*builder.build(f.image), opt), s); };
    // DTT-OPT: cascades and calibrated scores; `plain` for the cascades alone (recall against
    // exhaustive matching of the same templates and scores).
    auto cascadeFrame = [&](const Frame& f, bool plain = false) {
      MatchOptions o = opt;
      o.method = MatchMethod::Auto;
      o.calibrated = !plain || s.calibrate;
      o.cascade_best = s.cascade_best;
      MatchTimings mt;
      auto r = postprocess(matcher.match(*builder.build(f.image), o, &mt), s);
      if (!plain) return r;  // counted once a frame, on the one-thread pass of the cascades alone
      cascade_counts.addCounts(mt);
      return r;
    };
    // --verify: each engine's one-thread detections rescored by the object ranker, on one thread,
    // in the same frame-by-frame turns as the matching (so the VM's drift hits all alike); what
    // falls below the detection threshold is dropped, as dtt-detect --verify does.
    std::vector<std::unique_ptr<Ranker>> rankers;
    for (const std::string& r : s.verify) rankers.push_back(std::make_unique<Ranker>(r));
    struct Job {
      EngineRun* run;
      const Model* mdl;
      const Ranker* ranker;
      double weight;
      std::string name;
      std::vector<std::vector<Match>> detections;
      std::vector<double> frame_ms;  // the verification alone
      int crops = 0, dropped = 0;
    };
    std::vector<Job> jobs;
    if (!s.verify.empty()) {
      std::vector<std::pair<EngineRun*, const Model*>> sources = {{&ours, model.get()}};
      if (plain) sources.insert(sources.begin(), {&base, plain.get()});
      if (s.dtt_opt) sources.push_back({&cascade, model.get()});
      for (size_t r = 0; r < rankers.size(); ++r) {
        const std::string suffix = r == 0 ? "+verify" : "+verify:" + fs::path(s.verify[r]).stem().string();
        for (const auto& [run, mdl] : sources)
          jobs.push_back({run, mdl, rankers[r].get(), s.verify_weight, run->name + suffix, {}, {}});
      }
      for (double w : s.verify_sweep) {
        char name[64];
        std::snprintf(name, sizeof name, "+verify@%g", w);
        jobs.push_back({sources.back().first, sources.back().second, rankers[0].get(), w,
                        sources.back().first->name + name, {}, {}});
      }
    }
    VerifyOptions vo;
    vo.threshold = s.threshold;
    std::vector<double> ratios;
    {
      opt.threads = 1;
      cv::setNumThreads(1);
      double t_ours = 0, t_lm = 0;
      for (size_t fi = 0; fi < frames.size(); ++fi) {
        const Frame& f = frames[fi];
        auto t0 = Clock::now();
        ours.detections.push_back(ourFrame(f));
        const double a = msSince(t0);
        t_ours += a;
        ours.frame_ms.push_back(a);
        if (plain) {
          t0 = Clock::now();
          base.detections.push_back(baseFrame(f));
          base.frame_ms.push_back(msSince(t0));
          base.ms_1 += base.frame_ms.back() / frames.size();
        }
        if (s.dtt_opt) {
          t0 = Clock::now();
          cascade.detections.push_back(cascadeFrame(f));
          const double c = msSince(t0);
          cascade.frame_ms.push_back(c);
          cascade.ms_1 += c / frames.size();
          cascade_ratios.push_back(a / std::max(c, 1e-6));
          t0 = Clock::now();
          cascade_only.push_back(cascadeFrame(f, true));
          cascade_only_ms += msSince(t0) / frames.size();
        }
        for (Job& job : jobs) {
          vo.weight = job.weight;
          VerifyStats vs;
          job.detections.push_back(verifyByRanking(job.run->detections[fi], *job.mdl, *job.ranker, f.image, vo, &vs));
          job.frame_ms.push_back(vs.ms);
          job.crops += vs.crops;
          job.dropped += vs.dropped;
        }
        if (!s.linemod) continue;
        t0 = Clock::now();
        theirs.detections.push_back(postprocess(lm.match(f.image, s.threshold), s));
        const double b = msSince(t0);
        t_lm += b;
        ratios.push_back(b / std::max(a, 1e-6));
      }
      ours.ms_1 = t_ours / frames.size();
      theirs.ms_1 = t_lm / frames.size();
      std::fprintf(stderr, "%s: one thread, in turns: ours %.1f ms, cv::linemod %.1f ms per frame\n", kTool, ours.ms_1,
                   theirs.ms_1);
    }
    {
      opt.threads = s.threads;
      double total = 0;
      for (const Frame& f : frames) {
        const auto t0 = Clock::now();
        ourFrame(f);
        total += msSince(t0);
      }
      ours.ms_all = total / frames.size();
      std::fprintf(stderr, "%s: ours, %d threads: %.1f ms per frame\n", kTool, s.threads, ours.ms_all);
      if (plain) {
        total = 0;
        for (const Frame& f : frames) {
          const auto t0 = Clock::now();
          baseFrame(f);
          total += msSince(t0);
        }
        base.ms_all = total / frames.size();
        std::fprintf(stderr, "%s: line2d beside dtt: %.1f ms per frame on one thread, %.1f on %d\n", kTool, base.ms_1,
                     base.ms_all, s.threads);
        fs::create_directories(out / base.name);
        writeDetections(out / base.name / "detections.jsonl", frames, base, *plain);
      }
      if (s.dtt_opt) {
        std::fprintf(stderr, "%s: one thread: dtt-opt %.1f ms per frame\n", kTool, cascade.ms_1);
        total = 0;
        for (const Frame& f : frames) {
          const auto t0 = Clock::now();
          cascadeFrame(f);
          total += msSince(t0);
        }
        cascade.ms_all = total / frames.size();
      }
    }
    fs::create_directories(out / ours.name);
    writeDetections(out / ours.name / "detections.jsonl", frames, ours, *model);
    // The same detections with their poses refined against the frame's edges (--refine-pose).
    // Starts: each detection's template pose and those of the next best raw matches of the same
    // object at the same place (box IoU >= 0.5), which NMS suppressed.
    struct PoseStats { double ms = 0; int ok = 0, n = 0; };
    auto refinePoses = [&](const EngineRun& run, const Model& mdl,
                           const std::function<std::vector<Match>(const Frame&)>& raw_of, PoseStats& st) {
      EngineRun r{run.name + "+pose", run.detections, 0, 0, run.templates, run.train_s, {}, {}};
      Renderer renderer;
      for (size_t i = 0; i < frames.size(); ++i) {
        cv::Mat gray;
        cv::cvtColor(frames[i].image, gray, cv::COLOR_BGR2GRAY);
        r.poses.emplace_back();
        const std::vector<Match> raw = raw_of(frames[i]);
        for (const Match& m : r.detections[i]) {
          const std::vector<Pose> starts = poseStarts(mdl, m, raw, s.pose_starts, nullptr, s.pose_separation);
          if (starts.empty()) {
            r.poses.back().push_back(Pose());
            continue;
          }
          const auto t0 = Clock::now();
          const PoseRefineResult res = refinePoseFromStarts(gray, meshes.at(static_cast<size_t>(m.object_id)), camera,
                                                            starts, renderer);
          st.ms += msSince(t0);
          ++st.n;
          st.ok += res.ok;
          r.poses.back().push_back(res.ok ? res.pose : starts.front());
        }
      }
      std::fprintf(stderr, "%s: %s: %d of %d refined, %.1f ms each\n", kTool, r.name.c_str(), st.ok, st.n,
                   st.n ? st.ms / st.n : 0.0);
      r.ms_1 = run.ms_1 + st.ms / std::max<size_t>(1, frames.size());
      fs::create_directories(out / r.name);
      writeDetections(out / r.name / "detections.jsonl", frames, r, mdl);
      return r;
    };
    EngineRun refined, refined_lm;
    PoseStats refine_stats, refine_lm_stats;
    if (s.refine_pose) {
      MatchOptions ro = opt;
      ro.threads = s.threads;
      refined = refinePoses(ours, *model, [&](const Frame& f) { return matcher.match(*builder.build(f.image), ro); },
                            refine_stats);
    }
    if (s.dtt_opt) {
      fs::create_directories(out / cascade.name);
      writeDetections(out / cascade.name / "detections.jsonl", frames, cascade, *model);
    }
    // --verify: the one-thread results came from the pass in turns; here the network on all threads.
    std::vector<EngineRun> verified;
    nlohmann::json verify_stats = nlohmann::json::object();
    for (Job& job : jobs) {
      const EngineRun* run = job.run;
      EngineRun v{job.name, std::move(job.detections), 0, 0, run->templates, run->train_s, {}, {}};
      const double ms = std::accumulate(job.frame_ms.begin(), job.frame_ms.end(), 0.0);
      v.ms_1 = run->ms_1 + ms / frames.size();
      // Against line2d, frame by frame: (the engine's matching + its verification) / line2d's matching.
      // line2d is `base` beside DTT templates, else `ours`.
      const EngineRun* line2d = plain ? &base : (!s.dtt ? &ours : nullptr);
      std::vector<double> against;
      for (size_t i = 0; line2d && i < frames.size(); ++i)
        against.push_back((run->frame_ms[i] + job.frame_ms[i]) / std::max(line2d->frame_ms[i], 1e-6));
      vo.weight = job.weight;
      cv::setNumThreads(s.threads);  // the network on all threads, timed alone
      double ms_all = 0;
      for (size_t i = 0; i < frames.size(); ++i) {
        VerifyStats vs;
        verifyByRanking(run->detections[i], *job.mdl, *job.ranker, frames[i].image, vo, &vs);
        ms_all += vs.ms;
      }
      cv::setNumThreads(1);
      v.ms_all = run->ms_all + ms_all / frames.size();
      std::sort(against.begin(), against.end());
      const double against_median = against.empty() ? NAN : against[against.size() / 2];
      std::fprintf(stderr, "%s: %s: %d crops, %.2f ms each, %.1f ms per frame (%.3fx line2d, median per frame); %d dropped below %.0f\n",
                   kTool, v.name.c_str(), job.crops, job.crops ? ms / job.crops : 0.0, ms / frames.size(),
                   against_median, job.dropped, s.threshold);
      verify_stats[v.name] = {{"ranker", job.ranker->description().path},
                              {"weight", job.weight}, {"crops", job.crops},
                              {"ms_per_crop", job.crops ? ms / job.crops : 0.0},
                              {"ms_per_frame", ms / frames.size()},
                              {"ms_per_frame_all_threads", ms_all / frames.size()}, {"dropped", job.dropped}};
      if (!against.empty()) verify_stats[v.name]["against_line2d_median_per_frame"] = against_median;
      fs::create_directories(out / v.name);
      writeDetections(out / v.name / "detections.jsonl", frames, v, *job.mdl);
      verified.push_back(std::move(v));
    }
    cv::setNumThreads(s.threads);
    if (s.linemod) {
      cv::setNumThreads(s.threads);
      const size_t n = std::min(frames.size(), static_cast<size_t>(s.linemod_timing_frames));
      double total = 0;
      for (size_t i = 0; i < n; ++i) {
        const auto t0 = Clock::now();
        postprocess(lm.match(frames[i].image, s.threshold), s);
        total += msSince(t0);
      }
      theirs.ms_all = total / n;
      std::fprintf(stderr, "%s: cv::linemod, %d threads: %.1f ms per frame over %zu frames\n", kTool, s.threads,
                   theirs.ms_all, n);
      writeDetections(out / "linemod" / "detections.jsonl", frames, theirs, lm.model());
      if (s.refine_pose)
        refined_lm = refinePoses(theirs, lm.model(), [&](const Frame& f) { return lm.match(f.image, s.threshold); },
                                 refine_lm_stats);
    }
    double median_ratio = NAN;
    if (!ratios.empty()) {
      std::sort(ratios.begin(), ratios.end());
      median_ratio = ratios[ratios.size() / 2];
    }

    // Scoring with dtt-eval: every GT instance counts; a second pass marks those under 50% visible difficult.
    nlohmann::json summary;
    summary["frames"] = frames.size();
    summary["data"] = data.string();
    summary["settings"] = {{"subdivisions", s.views.subdivisions},
                           {"elevation", {s.views.elevation_min, s.views.elevation_max}},
                           {"azimuth", {s.views.azimuth_min, s.views.azimuth_max}},
                           {"inplane", {s.views.inplane.min, s.views.inplane.max, s.views.inplane.step}},
                           {"distances_mm", s.views.distances},
                           {"views_per_object", sampleViews(s.views).size()},
                           {"features", s.features.num_features},
                           {"dtt", s.dtt ? nlohmann::json{{"candidates", s.dtt_candidates}, {"negatives", s.negatives}, {"tune", s.dtt_tune}}
                                         : nlohmann::json(nullptr)},
                           {"calibrated", s.calibrate},
                           {"calibration_quantile", s.calibration_quantile},
                           {"calibration_windows", s.calibration_windows},
                           {"threshold", s.threshold},
                           {"color_check", s.color_check},
                           {"coarse_threshold", s.coarse_threshold},
                           {"cascade_best", s.cascade_best},
                           {"pyramid", s.pyramid},
                           {"nms", {{"mode", nmsModeName(s.nms.mode)}, {"iou", s.nms.iou}}},
                           {"per_object", s.per_object},
                           {"params", {{"T", model->params.T}, {"weak", model->params.weak_threshold},
                                       {"strong", model->params.strong_threshold}}}};
    std::vector<const EngineRun*> runs;
    if (plain) runs.push_back(&base);
    runs.push_back(&ours);
    if (s.refine_pose) runs.push_back(&refined);
    if (s.dtt_opt) runs.push_back(&cascade);
    if (s.linemod) runs.push_back(&theirs);
    if (s.linemod && s.refine_pose) runs.push_back(&refined_lm);
    for (const EngineRun& v : verified) runs.push_back(&v);
    for (const EngineRun* r : runs) {
      const fs::path dir = out / r->name;
      nlohmann::json e;
      e["templates"] = r->templates;
      e["train_s"] = r->train_s;
      e["ms_per_frame_1_thread"] = r->ms_1;
      e["ms_per_frame_all_threads"] = r->ms_all;
      e["threads_all"] = s.threads;
      e["frames_timed_all_threads"] =
          r == &theirs ? std::min(frames.size(), static_cast<size_t>(s.linemod_timing_frames)) : frames.size();
      e["metrics"] = score(eval, scene, dir / "detections.jsonl", dir / "eval", 0);
      e["metrics_visib50"] = score(eval, scene, dir / "detections.jsonl", dir / "eval-visib50", 0.5);
      summary["engines"][r->name] = e;
    }
    if (s.dtt_opt) {
      // Recall of the cascades against exhaustive matching of the same templates: exhaustive
      // detections (after NMS and the cap) that the cascade run reproduces, same template and place.
      size_t exh = 0, same = 0;
      for (size_t i = 0; i < frames.size(); ++i)
        for (const Match& a : ours.detections[i]) {
          ++exh;
          for (const Match& b : cascade_only[i])
            if (a.template_id == b.template_id && a.x == b.x && a.y == b.y) { ++same; break; }
        }
      std::sort(cascade_ratios.begin(), cascade_ratios.end());
      nlohmann::json stages = nlohmann::json::array();
      for (size_t i = 0; i < cascade_counts.stage_in.size(); ++i)
        stages.push_back({{"in", cascade_counts.stage_in[i]}, {"rejected", cascade_counts.stage_rejected[i]},
                          {"rejected_share", cascade_counts.stage_in[i] ? static_cast<double>(cascade_counts.stage_rejected[i]) /
                                                                              cascade_counts.stage_in[i] : 0.0}});
      summary["cascades"] = {
          {"clusters", model->cascades.size()},
          {"build_s", cascade_ms / 1000},
          {"recall_vs_exhaustive", exh ? static_cast<double>(same) / exh : 1.0},
          {"cascades_alone_ms_1_thread", cascade_only_ms},
          {"calibrated", true},
          {"exhaustive_detections", exh},
          {"speedup_median_per_frame", cascade_ratios.empty() ? 0.0 : cascade_ratios[cascade_ratios.size() / 2]},
          {"windows", cascade_counts.windows},
          {"windows_passed", cascade_counts.windows_passed},
          {"stages", stages}};
      std::fprintf(stderr, "%s: dtt-opt: recall vs exhaustive %.4f (%zu of %zu), %.2fx median per frame\n", kTool,
                   exh ? static_cast<double>(same) / exh : 1.0, same, exh,
                   cascade_ratios.empty() ? 0.0 : cascade_ratios[cascade_ratios.size() / 2]);
    }
    if (!s.verify.empty())
      summary["verification"] = {{"rankers", s.verify}, {"weight", s.verify_weight}, {"engines", verify_stats}};
    if (s.refine_pose)
      summary["pose_refinement"] = {
          {"starts", s.pose_starts},
          {"separation_deg", s.pose_separation},
          {"ours", {{"refined", refine_stats.ok}, {"detections", refine_stats.n},
                    {"ms_per_detection", refine_stats.n ? refine_stats.ms / refine_stats.n : 0.0}}},
          {"linemod", {{"refined", refine_lm_stats.ok}, {"detections", refine_lm_stats.n},
                       {"ms_per_detection", refine_lm_stats.n ? refine_lm_stats.ms / refine_lm_stats.n : 0.0}}}};
    summary["wall_s"] = msSince(t_start) / 1000;
    summary["speedup_1_thread"] = {{"mean_ms_ratio", theirs.ms_1 / std::max(ours.ms_1, 1e-9)},
                                   {"median_per_frame_ratio", median_ratio}};

    // Markdown table, both engines side by side.
    std::string md =
        "| object | engine | AP@0.5 | AP@0.7 | AuC | P@R50 | P@R70 | rot. err. median (deg) | MSPD recall | ADD(-S) recall |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n";
    std::vector<std::string> names;
    for (const auto& o : kObjects) names.push_back(o.second);
    names.push_back("mean");
    for (const std::string& n : names)
      for (const EngineRun* r : runs) {
        const auto& m = summary["engines"][r->name]["metrics"];
        const nlohmann::json& j = n == "mean" ? m["mean"] : m["objects"].value(n, nlohmann::json::object());
        md += "| " + n + " | " + r->name + " | " + cell(num(j, "ap50")) + " | " + cell(num(j, "ap70")) + " | " +
              cell(num(j, "auc")) + " | " + cell(num(j, "p_at_r50")) + " | " + cell(num(j, "p_at_r70")) + " | " +
              cell(num(j, "rot_err_median_deg"), 1) + " | " + cell(num(j, "mspd_recall")) + " | " +
              cell(num(j, "add_recall")) + " |\n";
      }
    md += "\n| engine | templates | ms/frame, 1 thread | ms/frame, " + std::to_string(s.threads) + " threads |\n|---|---|---|---|\n";
    for (const EngineRun* r : runs)
      md += "| " + r->name + " | " + std::to_string(r->templates) + " | " + cell(r->ms_1, 1) + " | " + cell(r->ms_all, 1) + " |\n";
    if (s.linemod)
      md += "\nOne thread, frames in turns: cv::linemod / " + ours.name + " = " + cell(theirs.ms_1 / std::max(ours.ms_1, 1e-9), 2) +
            "x on the mean, " + cell(median_ratio, 2) + "x median per frame.\n";
    std::ofstream(out / "summary.md") << md;
    std::ofstream(out / "summary.json") << summary.dump(2) << '\n';
    std::printf("%s\n", md.c_str());
    std::fprintf(stderr, "%s: wrote %s (%.0f s in all)\n", kTool, (out / "summary.json").c_str(), msSince(t_start) / 1000);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return 1;
  }
}
