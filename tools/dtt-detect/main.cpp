// dtt-detect: finds a model's objects in images and prints one JSON line per image.
#include "cli.hpp"

#include "dtt/detection_json.hpp"
#include "dtt/draw.hpp"
#include "dtt/matcher.hpp"
#include "dtt/model.hpp"
#include "dtt/nms.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/proposals.hpp"
#include "dtt/rank.hpp"
#include "dtt/refine.hpp"
#include "dtt/verify.hpp"
#ifdef DTT_HAVE_CAMERA_IO
#include "dtt/camera_io.hpp"
#endif

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>

namespace {

const char* kTool = "dtt-detect";

void help() {
  const dtt::NmsOptions nms;
  std::printf(
      "Usage: dtt-detect --model MODEL [options] IMAGE...\n"
      "Detects the model's objects in each image and writes one JSON line per image to stdout:\n"
      "  {\"image\": \"a.png\", \"width\": 640, \"height\": 480, \"detections\": [{\"object\": \"part\",\n"
      "   \"score\": 91.5, \"box\": [x, y, w, h], \"rbox\": [cx, cy, w, h, angle], \"template_id\": 17,\n"
      "   \"rotation\": 30.0, \"scale\": 1.0, \"view_id\": 0, \"placement\": [x, y]}]}\n"
      "Detections of posed templates (learnt from meshes) also carry \"pose\": {\"R\": [...], \"t\": [...]};\n"
      "refined ones \"refined\": true and \"fit\"; with --contour, \"contour\": [[x, y], ...].\n"
      "The defaults are the dttdetect element's: the same model on the same frames gives the same\n"
      "detections through either.\n\n"
      "  --model MODEL         model file from dtt-train\n"
      "  --threshold PCT       minimum score in percent, 0..100 (default %g)\n"
      "  --nms IOU             overlap above which the weaker detection is dropped (default %g; 1 = off)\n"
      "  --nms-mode MODE       per-object | across-objects | largest-wins (default %s)\n"
      "  --nms-overlap M       box | rbox (rotated boxes) | mask (the parts' outlines) (default %s)\n"
      "  --refine MODE         none | fast | full: sub-pixel, sub-degree position, angle and scale of\n"
      "                        image-learnt parts, after dropping duplicates; refined matches that\n"
      "                        find under --min-fit of their edges are dropped (default none)\n"
      "  --min-fit F           verification after refinement, 0..1 (default %g; 0 = keep all)\n"
      "  --contour             add each detection's contour to its JSON\n"
      "  --color-check MIN     drop matches whose colours agree with the template's colour samples at\n"
      "                        fewer than MIN (0..1) of them (default 0 = off; needs colour images and a\n"
      "                        model learnt from colour images or meshes)\n"
      "  --max-detections N    keep the best N per image after NMS (default 0 = all)\n"
      "  --max-per-object N    keep the best N of each object after NMS (default 0 = all); bounds\n"
      "                        --verify's crops\n"
      "  --objects A,B         only look for these objects (with --search first-match: in this order)\n"
      "  --search S            all (default: every object's detections), first-match (the objects\n"
      "                        one after the other, stopping at the first with a detection; in the\n"
      "                        order of --rank when given, else of --objects) or ranked (with --rank:\n"
      "                        only the --top-k objects the network ranks first)\n"
      "  --rank NET            rank the objects on each whole image first with the ranking network NET\n"
      "                        (the .json descriptor from dtt-rank-train); the JSON line gets\n"
      "                        \"ranking\": [{\"object\", \"score\"}, ...], best first\n"
      "  --proposals N         with --rank: rank up to N class-agnostic regions the engine proposes\n"
      "                        (a few templates of every object, dtt/proposals.hpp), each on its\n"
      "                        own, instead of the whole image (the whole image when it proposes\n"
      "                        none); first-match then searches each region. The JSON line gets\n"
      "                        \"rankings\": [{\"box\": [x, y, w, h], \"ranking\": [...]}, ...]\n"
      "  --proposal-templates K  templates per object that propose (default 16; 0 = all, slow)\n"
      "  --proposal-threshold T  the score a proposing detection needs (default 80)\n"
      "  --top-k K             objects the ranking keeps (default 0 = all)\n"
      "  --verify NET          after NMS, rescore every detection by the ranking network NET on its\n"
      "                        box: score + W * ln(p), p its object's probability; those that fall\n"
      "                        under --threshold are dropped (dtt/verify.hpp; about 2 ms a detection)\n"
      "  --verify-weight W     score points per nat of p, 0..100 (default %g)\n"
      "  --min-score S         objects the network scores under S (0..1) are left out (default 0)\n"
      "  --rank-confidence C   --search first-match after --rank: a detection ends the search only\n"
      "                        once the objects tried hold this share (0..1) of the ranking's scores;\n"
      "                        the detections of every object tried are kept (default 0.7;\n"
      "                        0 = stop at the first object with a detection)\n"
      "  --threads N           matching threads (default %d)\n"
      "  --method M            auto (default: the model's DTT-OPT cascades where it has them) or\n"
      "                        exhaustive (every template everywhere)\n"
      "  --cascade-best K      --method auto: per window that passes a cascade, only the K templates\n"
      "                        of its cluster that score best there go on (default %d: all)\n"
      "  --plain-scores        ignore the model's calibrated scores (the threshold then applies to\n"
      "                        the templates' own scores)\n"
      "  --camera FILE         intrinsics JSON for the poses (default: the model's own camera)\n"
      "  --annotate DIR        write each image with its detections drawn to DIR\n"
      "  --draw FLAGS          what --annotate draws: box, rbox, contour, label, features, pose,\n"
      "                        joined by + (default box+label+features+pose)\n"
      "  --repeat K            match each image K times and print the median milliseconds per stage\n"
      "                        (gradients, response, matching, nms, total) as a JSON line on stderr\n"
      "  -h, --help            this help\n\n"
      "Exit codes: 0 ok, 1 failure (unreadable model or image), 2 usage error.\n",
      dtt::defaults::kThreshold, nms.iou, dtt::nmsModeName(nms.mode), dtt::nmsOverlapName(nms.overlap),
      dtt::RefineOptions().min_fit, dtt::VerifyOptions().weight, dtt::defaults::kThreads, dtt::defaults::kCascadeBest);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string baseName(const std::string& p) {
  const size_t s = p.find_last_of('/');
  return s == std::string::npos ? p : p.substr(s + 1);
}

bool writeAtomically(const std::string& path, const cv::Mat& img) {
  const size_t dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? ".png" : path.substr(dot);
  const std::string tmp = path + ".tmp" + ext;
  if (!cv::imwrite(tmp, img)) return false;
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Our own messages name the file and the problem; OpenCV\'s warnings would only repeat them.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  using namespace dtt;
  cli::Args args(argc, argv,
                 {"model", "threshold", "color-check", "nms", "nms-mode", "max-detections", "max-per-object", "objects", "threads", "annotate", "repeat",
                  "camera", "method", "cascade-best", "nms-overlap", "refine", "min-fit", "draw", "search", "rank", "top-k", "min-score", "rank-confidence",
                  "proposals", "proposal-templates", "proposal-threshold", "verify", "verify-weight"},
                 {"help", "plain-scores", "contour"});
  if (args.has("help")) { help(); return cli::kOk; }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (!args.has("model")) return cli::usageError(kTool, "--model is required");
  if (args.positional().empty()) return cli::usageError(kTool, "give at least one image");
  MatchOptions opt;
  opt.threshold = static_cast<float>(args.number("threshold", opt.threshold, 0, 100));
  opt.color_check = static_cast<float>(args.number("color-check", opt.color_check, 0, 1));
  NmsOptions nms_opt;
  nms_opt.iou = static_cast<float>(args.number("nms", nms_opt.iou, 0, 1));
  nms_opt.max_detections = args.integer("max-detections", nms_opt.max_detections, 0, 1000000);
  nms_opt.max_per_object = args.integer("max-per-object", nms_opt.max_per_object, 0, 1000000);
  opt.threads = args.integer("threads", opt.threads, 1, 256);
  const int repeat = args.integer("repeat", 1, 1, 100000);
  opt.calibrated = !args.has("plain-scores");
  opt.cascade_best = args.integer("cascade-best", opt.cascade_best, 0, 64);
  if (args.has("method")) {
    const std::string m = args.get("method");
    if (m != "auto" && m != "exhaustive") return cli::usageError(kTool, "--method must be auto or exhaustive");
    opt.method = m == "auto" ? MatchMethod::Auto : MatchMethod::Exhaustive;
  }
  if (args.has("search")) {
    const std::string m = args.get("search");
    if (m != "all" && m != "first-match" && m != "ranked")
      return cli::usageError(kTool, "--search must be all, first-match or ranked");
    opt.search = m == "all" ? SearchMode::All : m == "ranked" ? SearchMode::Ranked : SearchMode::FirstMatch;
    if (opt.search == SearchMode::Ranked && !args.has("rank")) return cli::usageError(kTool, "--search ranked needs --rank NET");
  }
  opt.rank_confidence =
      static_cast<float>(args.number("rank-confidence", defaults::kRankConfidence, 0, 1));
  const int top_k = args.integer("top-k", 0, 0, 1000000);
  ProposalOptions popt;
  popt.max_regions = args.integer("proposals", 0, 1, 1024);
  popt.templates_per_object = args.integer("proposal-templates", popt.templates_per_object, 0, 1 << 20);
  popt.threshold = static_cast<float>(args.number("proposal-threshold", popt.threshold, 0, 100));
  popt.color_check = opt.color_check;
  if (args.has("proposals") && !args.has("rank")) return cli::usageError(kTool, "--proposals needs --rank NET");
  if ((args.has("proposal-templates") || args.has("proposal-threshold")) && !args.has("proposals"))
    return cli::usageError(kTool, "--proposal-templates and --proposal-threshold need --proposals N");
  const double min_score = args.number("min-score", 0, 0, 1);
  if (args.has("nms-mode") && !parseNmsMode(args.get("nms-mode"), nms_opt.mode))
    return cli::usageError(kTool, "--nms-mode must be per-object, across-objects or largest-wins");
  if (args.has("nms-overlap") && !parseNmsOverlap(args.get("nms-overlap"), nms_opt.overlap))
    return cli::usageError(kTool, "--nms-overlap must be box, rbox or mask");
  RefineOptions refine;
  if (args.has("refine") && !parseRefineMode(args.get("refine"), refine.mode))
    return cli::usageError(kTool, "--refine must be none, fast or full");
  refine.min_fit = static_cast<float>(args.number("min-fit", refine.min_fit, 0, 1));
  unsigned draw = kDrawBox | kDrawLabel | kDrawFeatures | kDrawPose;
  if (args.has("draw") && !parseDrawFlags(args.get("draw"), draw))
    return cli::usageError(kTool, "--draw takes box, rbox, contour, label, features and pose joined by +");
  const bool with_contour = args.has("contour");
  VerifyOptions verify_opt;
  verify_opt.weight = args.number("verify-weight", verify_opt.weight, 0, 100);
  verify_opt.threshold = opt.threshold;
  if (args.has("verify-weight") && !args.has("verify")) return cli::usageError(kTool, "--verify-weight needs --verify NET");
  if (!args.ok()) return cli::usageError(kTool, args.error());

  std::shared_ptr<const Model> model;
  try {
    model = std::make_shared<const Model>(loadModel(args.get("model")));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
  std::string objects_error;
  if (!model->objectIds(args.get("objects"), opt.objects, objects_error))
    return cli::usageError(kTool, "--objects: " + objects_error);
  // Intrinsics of the images, when they differ from those the model was rendered with.
  Camera camera = model->camera;
  if (args.has("camera")) {
#ifdef DTT_HAVE_CAMERA_IO
    try {
      camera = loadCamera(args.get("camera"));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", kTool, e.what());
      return cli::kFailure;
    }
#else
    std::fprintf(stderr, "%s: this build cannot read camera files\n", kTool);
    return cli::kFailure;
#endif
  }
  std::unique_ptr<Ranker> ranker;
  std::vector<std::string> ranked_names;  // the model's objects the ranking may list
  if (args.has("rank")) {
    try {
      ranker = std::make_unique<Ranker>(args.get("rank"));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", kTool, e.what());
      return cli::kFailure;
    }
    for (size_t id = 0; id < model->objects.size(); ++id)
      if (opt.objects.empty() || std::count(opt.objects.begin(), opt.objects.end(), static_cast<int>(id)))
        ranked_names.push_back(model->objects[id].name);
  }
  std::unique_ptr<Ranker> verifier;
  if (args.has("verify")) {
    try {
      verifier = std::make_unique<Ranker>(args.get("verify"));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", kTool, e.what());
      return cli::kFailure;
    }
  }
  std::unique_ptr<RegionProposer> proposer;
  if (args.has("proposals")) proposer = std::make_unique<RegionProposer>(*model, popt);
  const Matcher matcher(model);
  PyramidBuilder builder(model->params);
  builder.setColorMaps(opt.color_check > 0);
  const std::string annotate_dir = args.get("annotate");
  int failures = 0;
  for (const std::string& path : args.positional()) {
    try {
      cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
      if (img.empty()) {
        std::fprintf(stderr, "%s: %s: cannot read the image (missing or not an image)\n", kTool, path.c_str());
        ++failures;
        continue;
      }
      std::vector<double> tk, tg, tr, tm, tf, tn, tv, tt;
      std::vector<Match> dets;
      std::vector<RegionRanking> rankings;
      int objects_matched = 0;
      for (int k = 0; k < repeat; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        PyramidTimings pt;
        std::shared_ptr<const FeaturePyramid> pyr;
        // Proposals need the maps first; the time to build them is the pyramid's, not the ranking's.
        if (proposer) pyr = builder.build(img, &pt);
        const auto tp0 = std::chrono::steady_clock::now();
        if (ranker) {
          std::vector<cv::Rect2d> boxes;
          if (proposer)
            for (const Proposal& p : proposer->propose(*pyr, opt.threads)) boxes.push_back(p.box);
          if (boxes.empty()) boxes.push_back(cv::Rect2d());  // the whole image
          const auto ranked = ranker->rank(img, boxes, ranked_names);
          rankings.clear();
          for (size_t i = 0; i < boxes.size(); ++i) {
            rankings.push_back(RegionRanking{boxes[i], ranked[i]});
            trimRanking(rankings.back().objects, top_k, min_score);
          }
        }
        const auto tr0 = std::chrono::steady_clock::now();
        if (!pyr) pyr = builder.build(img, &pt);
        MatchTimings mt;
        std::vector<Match> raw = matchRanked(matcher, *pyr, opt, rankings, &mt);
        objects_matched = mt.objects_tried;
        const auto t1 = std::chrono::steady_clock::now();
        raw = refineMatches(img, *model, raw, refine);
        const auto t2 = std::chrono::steady_clock::now();
        dets = nms(raw, nms_opt, model.get());
        const auto t2v = std::chrono::steady_clock::now();
        if (verifier) dets = verifyByRanking(dets, *model, *verifier, img, verify_opt);
        const auto t3 = std::chrono::steady_clock::now();
        tk.push_back(std::chrono::duration<double, std::milli>(tr0 - tp0).count());
        tg.push_back(pt.gradients_ms + pt.color_ms);
        tr.push_back(pt.response_ms);
        tm.push_back(mt.matching_ms);
        tf.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
        tn.push_back(std::chrono::duration<double, std::milli>(t2v - t2).count());
        tv.push_back(std::chrono::duration<double, std::milli>(t3 - t2v).count());
        tt.push_back(std::chrono::duration<double, std::milli>(t3 - t0).count());
      }
      nlohmann::json line = {{"image", path}, {"width", img.cols}, {"height", img.rows}};
      nlohmann::json arr = nlohmann::json::array();
      for (const Match& m : dets) {
        const Pose pose = estimatePose(*model, m, &camera);
        arr.push_back(toJson(makeRecord(*model, m, &pose, with_contour)));
      }
      line["detections"] = arr;
      auto rankingJson = [](const RegionRanking& rr) {
        nlohmann::json r = nlohmann::json::array();
        for (const ObjectScore& o : rr.objects) r.push_back({{"object", o.object}, {"score", o.score}});
        return r;
      };
      if (ranker && !proposer) line["ranking"] = rankingJson(rankings[0]);
      if (proposer) {
        nlohmann::json all = nlohmann::json::array();
        for (const RegionRanking& rr : rankings) {
          nlohmann::json box = nullptr;  // null: the whole image (nothing proposed)
          if (!rr.wholeFrame()) box = {rr.box.x, rr.box.y, rr.box.width, rr.box.height};
          all.push_back({{"box", box}, {"ranking", rankingJson(rr)}});
        }
        line["rankings"] = all;
      }
      std::cout << line.dump() << std::endl;
      if (args.has("repeat")) {
        nlohmann::json t = {{"image", path},
                            {"repeat", repeat},
                            {"threads", opt.threads},
                            {"templates", model->templates.size()},
                            {"objects_matched", objects_matched},
                            {"rank", median(tk)},
                            {"gradients", median(tg)},
                            {"response", median(tr)},
                            {"matching", median(tm)},
                            {"refine", median(tf)},
                            {"nms", median(tn)},
                            {"verify", median(tv)},
                            {"total", median(tt)}};
        std::cerr << t.dump() << std::endl;
      }
      if (!annotate_dir.empty()) {
        drawDetections(img, *model, dets, draw, &camera);
        const std::string out = annotate_dir + "/" + baseName(path);
        if (!writeAtomically(out, img)) {
          std::fprintf(stderr, "%s: %s: cannot write the annotated image\n", kTool, out.c_str());
          ++failures;
        }
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s: %s\n", kTool, path.c_str(), e.what());
      ++failures;
    }
  }
  return failures ? cli::kFailure : cli::kOk;
}
