// Object ranking benchmark (issue 14): how well the ranking network ranks the true object on the
// real LM-O frames, what it costs, and what first-match search with it saves against matching
// every object (speed, objects and templates matched, recall and F1 against the threshold).
#include "cli.hpp"
#include "lmo_data.hpp"
#include "stats.hpp"

#include "dtt/matcher.hpp"
#include "dtt/model.hpp"
#include "dtt/nms.hpp"
#include "dtt/proposals.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/rank.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const char* kTool = "dtt-bench-rank";

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

double boxIou(const cv::Rect& a, const cv::Rect& b) {
  const double i = (a & b).area();
  return i > 0 ? i / (a.area() + b.area() - i) : 0.0;
}

void help() {
  std::printf(
      "Usage: dtt-bench-rank --net NET [--model MODEL] [options]\n"
      "Average rank of the true object on crops around every ground-truth instance of the LM-O\n"
      "frames (the network's own context), the network's cost, and with --model (the 8 LM-O\n"
      "objects, e.g. bench/rank/run.sh trains it) search all against first-match, unranked and\n"
      "ranked, on windows around each well-visible instance (alone and pasted into VGA frames),\n"
      "ranking the whole image or the instance's box as an upstream ROI, and on the LM-O frames\n"
      "with every such instance as a ROI: ms, objects and templates matched, recall, precision\n"
      "and F1 against the threshold. Prints a JSON summary on stdout.\n\n"
      "  --net NET             ranker descriptor (models/rank/lmo-rank.json)\n"
      "  --model MODEL         the LM-O objects' templates (names ape, can, ...)\n"
      "  --data DIR            data folder (default $DTT_DATA, else ../shared/data)\n"
      "  --exclude-image ID    a frame used in training, left out of every figure (default 3)\n"
      "  --window F            search window side over the instance's longer side (default 2)\n"
      "  --thresholds LIST     thresholds of the F1 curves (default 75,80,85,90,95)\n"
      "  --threshold T         the threshold of the speed figures (default 85)\n"
      "  --windows N           at most N windows, spread over the sequence (default 0 = all)\n"
      "  --canvas WxH          also search each window pasted at a random place into a frame of this\n"
      "                        size made of a background photo (default 640x480; 0 = windows only)\n"
      "  --backgrounds DIR     photos for those frames (default opencv-doc's)\n"
      "  --threads N           the all-threads pass (default 0 = the machine's)\n"
      "  --confidence C        the rank confidence of the confident first-match search, 0..1\n"
      "                        (default 0.7, the engine's; MatchOptions::rank_confidence)\n"
      "  --proposal-templates N  templates per object of the class-agnostic region proposals\n"
      "                        (default 16; dtt/proposals.hpp)\n"
      "  --proposal-threshold T  their threshold (default 80)\n"
      "  --proposals N         at most N proposed regions a frame (default 8)\n"
      "  --out FILE            also write the JSON summary to FILE\n"
      "  --dump FILE           per window, one JSON line: its ROI ranking and each object's own\n"
      "                        search in the ROI (detections, best score, found), to study stop rules;\n                        no timings then\n");
}

struct Window {
  const dtt::bench::Frame* frame;
  size_t target;  // index into frame->gt
  cv::Rect rect;  // the window in the frame
};

// What one search runs on: the window itself, or the window pasted into a VGA frame.
struct SearchImage {
  cv::Mat image;
  cv::Rect window;    // where the window lies in `image` (the region ranked)
  cv::Point to_lmo;   // image coordinates + to_lmo = LM-O frame coordinates
  cv::Rect target;    // the instance's box (bbox_visib) in `image`: the region an upstream ROI gives
};

struct Run {
  double ms = 0;
  int objects = 0;
  size_t templates = 0;
  int covered = 0;  // proposals: whether a proposed region holds the target
  std::vector<dtt::Match> dets;  // in window coordinates, after NMS
};

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  cli::Args args(argc, argv,
                 {"net", "model", "data", "exclude-image", "window", "thresholds", "threshold", "windows", "threads",
                  "out", "canvas", "backgrounds", "dump", "confidence", "proposal-templates", "proposal-threshold",
                  "proposals"},
                 {"help"});
  if (args.has("help")) {
    help();
    return cli::kOk;
  }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (!args.has("net")) return cli::usageError(kTool, "--net is required");
  const int exclude = args.integer("exclude-image", 3, -1, 1 << 30);
  const double window_factor = args.number("window", 2.0, 1.0, 10.0);
  const float threshold = static_cast<float>(args.number("threshold", 85, 0, 100));
  const int max_windows = args.integer("windows", 0, 0, 1 << 30);
  const float confidence = static_cast<float>(args.number("confidence", defaults::kRankConfidence, 0, 1));
  int threads = args.integer("threads", 0, 0, 256);
  ProposalOptions popt;
  popt.templates_per_object = args.integer("proposal-templates", popt.templates_per_object, 1, 1 << 20);
  popt.threshold = static_cast<float>(args.number("proposal-threshold", popt.threshold, 0, 100));
  popt.max_regions = args.integer("proposals", popt.max_regions, 1, 1024);
  popt.color_check = 0.8f;  // the searches' own (below)
  if (threads == 0) threads = std::max(1, cv::getNumberOfCPUs());
  std::vector<float> thresholds = {75, 80, 85, 90, 95};
  if (args.has("thresholds")) {
    thresholds.clear();
    std::stringstream ss(args.get("thresholds"));
    std::string t;
    while (std::getline(ss, t, ',')) thresholds.push_back(std::stof(t));
  }
  cv::Size canvas(640, 480);
  if (args.has("canvas")) {
    if (args.get("canvas") == "0") canvas = cv::Size();
    else if (std::sscanf(args.get("canvas").c_str(), "%dx%d", &canvas.width, &canvas.height) != 2 ||
             canvas.width < 64 || canvas.height < 64)
      return cli::usageError(kTool, "--canvas wants WxH (at least 64x64) or 0");
  }
  const std::string bg_dir = args.get("backgrounds", "/usr/share/doc/opencv-doc/examples/data");
  std::ofstream dump;
  if (args.has("dump")) {
    dump.open(args.get("dump"));
    if (!dump) return cli::usageError(kTool, "cannot write " + args.get("dump"));
  }
  if (!args.ok()) return cli::usageError(kTool, args.error());

  try {
    const std::vector<bench::Frame> frames = bench::loadLmoScene(bench::dataDir(args.get("data")));
    const Ranker ranker(args.get("net"));
    const double context = ranker.description().context;
    nlohmann::json summary = {{"net", args.get("net")}, {"excluded_image", exclude}};

    // 1. Average rank of the true object on the crops, by visibility.
    struct Crop {
      int obj_id;
      double visib;
      cv::Mat crop;
    };
    std::vector<Crop> crops;
    for (const bench::Frame& f : frames) {
      if (f.image_id == exclude) continue;
      const cv::Mat img = cv::imread(f.path, cv::IMREAD_COLOR);
      for (const bench::GtInstance& g : f.gt)
        if (g.box.area() > 0)
          crops.push_back({g.obj_id, g.visib_fract, rankingCrop(img, cv::Rect2d(g.box), context,
                                                                ranker.description().input_size)});
    }
    std::vector<cv::Mat> tiles;
    for (const Crop& c : crops) tiles.push_back(c.crop);
    const auto scores = ranker.score(tiles);
    nlohmann::json ranks = nlohmann::json::array();
    for (double min_visib : {0.0, 0.1, 0.5}) {
      double sum = 0;
      int n = 0, top1 = 0, top2 = 0;
      std::map<std::string, std::pair<double, int>> per_object;
      for (size_t i = 0; i < crops.size(); ++i) {
        if (crops[i].visib < min_visib) continue;
        const std::string name = bench::lmoName(crops[i].obj_id);
        int r = 0;
        for (size_t k = 0; k < scores[i].size(); ++k)
          if (scores[i][k].object == name) r = static_cast<int>(k) + 1;
        sum += r;
        ++n;
        top1 += r == 1;
        top2 += r <= 2;
        per_object[name].first += r;
        per_object[name].second += 1;
      }
      nlohmann::json po;
      for (const auto& [name, v] : per_object) po[name] = v.first / v.second;
      ranks.push_back({{"min_visib_fract", min_visib}, {"crops", n}, {"average_rank", sum / std::max(1, n)},
                       {"top1", static_cast<double>(top1) / std::max(1, n)},
                       {"top2", static_cast<double>(top2) / std::max(1, n)}, {"per_object", po}});
      std::fprintf(stderr, "%s: visib >= %.1f: %d crops, average rank %.3f (random 4.5), top-1 %.3f, top-2 %.3f\n",
                   kTool, min_visib, n, sum / std::max(1, n), static_cast<double>(top1) / std::max(1, n),
                   static_cast<double>(top2) / std::max(1, n));
    }
    summary["real_crops"] = ranks;

    // The network's cost: one crop at a time, one thread and all threads.
    nlohmann::json cost;
    for (int t : {1, threads}) {
      cv::setNumThreads(t);
      std::vector<double> ms;
      for (size_t i = 0; i < std::min<size_t>(tiles.size(), 200); ++i) {
        const auto t0 = Clock::now();
        ranker.score({tiles[i]});
        ms.push_back(msSince(t0));
      }
      cost[t == 1 ? "one_thread_ms" : "all_threads_ms"] = bench::median(ms);
      std::fprintf(stderr, "%s: network %.2f ms a crop (median, %d thread%s)\n", kTool, bench::median(ms), t,
                   t == 1 ? "" : "s");
    }
    cv::setNumThreads(-1);
    cost["threads"] = threads;
    summary["network_cost"] = cost;

    // 2. Search: all against first-match, on windows around each well-visible instance.
    if (args.has("model")) {
      const auto model = std::make_shared<const Model>(loadModel(args.get("model")));
      const Matcher matcher(model);
      PyramidBuilder builder(model->params);
      const auto pt0 = Clock::now();
      const RegionProposer proposer(*model, popt);
      std::fprintf(stderr, "%s: proposals from %zu templates (%d an object), chosen in %.0f ms\n", kTool,
                   proposer.model().templates.size(), popt.templates_per_object, msSince(pt0));
      // The proposer's regions of an image, ranked one by one (what dttrank regions=proposals does).
      // `covered` (optional): the boxes some region holds (inRegion), of `targets`.
      auto proposedRankings = [&](const cv::Mat& image, const FeaturePyramid& pyr, const std::vector<cv::Rect>& targets,
                                  int* covered, int nthreads) {
        std::vector<cv::Rect2d> boxes;
        for (const Proposal& p : proposer.propose(pyr, nthreads)) boxes.push_back(p.box);
        std::vector<RegionRanking> r;
        const auto ranked = boxes.empty() ? std::vector<std::vector<ObjectScore>>() : ranker.rank(image, boxes);
        for (size_t i = 0; i < boxes.size(); ++i) r.push_back({boxes[i], ranked[i]});
        if (covered)
          for (const cv::Rect& t : targets)
            *covered += std::any_of(boxes.begin(), boxes.end(), [&](const cv::Rect2d& b) { return inRegion(t, b); });
        return r;
      };
      std::vector<size_t> per_object_templates(model->objects.size(), 0);
      for (const Template& t : model->templates) ++per_object_templates[t.object_id];
      std::vector<Window> windows;
      for (const bench::Frame& f : frames) {
        if (f.image_id == exclude) continue;
        for (size_t g = 0; g < f.gt.size(); ++g) {
          const bench::GtInstance& gi = f.gt[g];
          if (gi.visib_fract < 0.5 || model->findObject(bench::lmoName(gi.obj_id)) < 0) continue;
          const int side = std::max(128, static_cast<int>(std::lround(std::max(gi.box.width, gi.box.height) * window_factor)));
          const cv::Point c(gi.box.x + gi.box.width / 2, gi.box.y + gi.box.height / 2);
          cv::Rect r(c.x - side / 2, c.y - side / 2, side, side);
          r &= cv::Rect(0, 0, 640, 480);
          windows.push_back({&f, g, r});
        }
      }
      if (max_windows > 0 && static_cast<int>(windows.size()) > max_windows) {
        std::vector<Window> kept;
        for (int i = 0; i < max_windows; ++i) kept.push_back(windows[i * windows.size() / max_windows]);
        windows = kept;
      }
      std::fprintf(stderr, "%s: %zu windows (instances with visib_fract >= 0.5), model %zu templates, %zu objects\n",
                   kTool, windows.size(), model->templates.size(), model->objects.size());
      NmsOptions nms_opt;
      // Ranking the whole image (no regions), or the instance's box as an upstream ROI would give
      // it (the network's own crop, searches in that region: dtt/rank.hpp matchRanked).
      enum Mode {
        kAll,
        kAllRegion,
        kFirstUnranked,
        kFirstRankedWhole,
        kFirstRankedRegion,
        kFirstConfidentRegion,
        kRankedTop2Region,
        kFirstConfidentProposals,
        kModes
      };
      const std::string confident = "first-match ranked, confidence " + fmt(confidence) + ", ROI";
      const std::string proposed = "first-match ranked, confidence " + fmt(confidence) + ", proposals";
      const char* mode_names[kModes] = {"all",
                                        "all, ROI",
                                        "first-match unranked, ROI",
                                        "first-match ranked, whole",
                                        "first-match ranked, ROI",
                                        confident.c_str(),
                                        "ranked top-2, ROI",
                                        proposed.c_str()};
      // A random but fixed object order per image for unranked first-match (the paper's baseline).
      std::mt19937 rng(7);
      // Every search: the LM-O benchmark's settings (colour check 0.8).
      auto options = [](float thr, int nthreads) {
        MatchOptions opt;
        opt.threshold = thr;
        opt.threads = nthreads;
        opt.color_check = 0.8f;
        opt.rank_confidence = 0;  // the paper's first-match; the confident mode sets its own
        return opt;
      };
      // A region's objects in a random order (tied scores would keep the model's order).
      auto shuffled = [&](const cv::Rect2d& box, std::mt19937& g) {
        RegionRanking u{box, {}};
        for (const ObjectInfo& o : model->objects) u.objects.push_back({o.name, 0});
        std::shuffle(u.objects.begin(), u.objects.end(), g);
        for (size_t k = 0; k < u.objects.size(); ++k) u.objects[k].score = 1.0f - 0.1f * static_cast<float>(k);
        return u;
      };
      auto search = [&](const SearchImage& si, Mode mode, float thr, int nthreads) {
        Run run;
        const auto t0 = Clock::now();
        MatchOptions opt = options(thr, nthreads);
        std::vector<RegionRanking> r;
        if (mode == kFirstRankedWhole) {
          r = {RegionRanking{cv::Rect2d(), ranker.rank(si.image(si.window), cv::Rect2d())}};
        } else if (mode == kFirstRankedRegion || mode == kFirstConfidentRegion || mode == kRankedTop2Region) {
          r = {RegionRanking{cv::Rect2d(si.target), ranker.rank(si.image, cv::Rect2d(si.target))}};
          if (mode == kRankedTop2Region) trimRanking(r[0].objects, 2, 0);
        } else if (mode == kFirstUnranked) {
          r = {shuffled(cv::Rect2d(si.target), rng)};
        }
        opt.search = mode == kAll || mode == kAllRegion ? SearchMode::All
                     : mode == kRankedTop2Region         ? SearchMode::Ranked
                                                         : SearchMode::FirstMatch;
        if (mode == kAllRegion) opt.regions = {cv::Rect2d(si.target)};
        if (mode == kFirstConfidentRegion) opt.rank_confidence = confidence;
        builder.setColorMaps(true);
        MatchTimings mt;
        std::vector<Match> raw;
        if (mode == kFirstConfidentProposals) {
          // The proposals need the whole frame's maps; the search then reuses them.
          const auto pyr = builder.build(si.image);
          r = proposedRankings(si.image, *pyr, {si.target}, &run.covered, nthreads);
          opt.search = SearchMode::FirstMatch;
          opt.rank_confidence = confidence;
          raw = matchRanked(matcher, *pyr, opt, r, &mt);
        } else {  // the maps of the part each search reads only (the whole frame without regions)
          raw = matchRanked(matcher, buildingSource(builder, si.image), si.image.size(), opt, r, &mt);
        }
        run.dets = nms(raw, nms_opt, model.get());
        run.ms = msSince(t0);
        run.objects = mt.objects_tried;
        if (mode == kAll || mode == kAllRegion) {
          run.templates = model->templates.size();
        } else if (mode == kRankedTop2Region) {
          for (int i : rankedObjectSet(r, *model, {})) run.templates += per_object_templates[i];
          run.objects = static_cast<int>(rankedObjectSet(r, *model, {}).size());
        } else {
          const std::vector<int> order = rankedObjectOrder(r, *model, {});
          for (int i = 0; i < mt.objects_tried && i < static_cast<int>(order.size()); ++i)
            run.templates += per_object_templates[order[i]];
          if (mode == kFirstConfidentProposals) run.templates += proposer.model().templates.size();
        }
        for (Match& m : run.dets) m.box += si.to_lmo;
        return run;
      };
      // Scores a window's detections: the target found (IoU >= 0.5, its object), and false
      // positives (detections that overlap no ground-truth instance of their object in the window).
      auto score = [&](const Window& w, const Run& run, int& tp, int& fp) {
        const bench::GtInstance& t = w.frame->gt[w.target];
        bool found = false;
        for (const Match& m : run.dets) {
          const cv::Rect b = m.box;
          const std::string name = model->objects[m.object_id].name;
          if (name == bench::lmoName(t.obj_id) && boxIou(b, t.box) >= 0.5) {
            found = true;
            continue;
          }
          bool other = false;
          for (const bench::GtInstance& g : w.frame->gt)
            if (name == bench::lmoName(g.obj_id) && boxIou(b, g.box) >= 0.5) other = true;
          if (!other) ++fp;
        }
        tp += found;
      };
      std::map<std::string, cv::Mat> images;
      for (const Window& w : windows)
        if (!images.count(w.frame->path)) images[w.frame->path] = cv::imread(w.frame->path, cv::IMREAD_COLOR);
      // The two sets: each window alone, and each pasted into a frame of a background photo.
      std::vector<std::pair<std::string, std::vector<SearchImage>>> sets(1);
      sets[0].first = "windows";
      for (const Window& w : windows)
        sets[0].second.push_back({images[w.frame->path](w.rect).clone(), cv::Rect(cv::Point(), w.rect.size()),
                                  w.rect.tl(), w.frame->gt[w.target].box - w.rect.tl()});
      if (!canvas.empty()) {
        std::vector<std::string> photos;
        for (const auto& e : fs::directory_iterator(bg_dir)) {
          const std::string ext = e.path().extension().string();
          if (ext == ".jpg" || ext == ".png") photos.push_back(e.path().string());
        }
        std::sort(photos.begin(), photos.end());
        std::vector<cv::Mat> bgs;
        for (const std::string& p : photos) {
          cv::Mat b = cv::imread(p, cv::IMREAD_COLOR);
          if (b.cols >= 200 && b.rows >= 200) {
            cv::resize(b, b, canvas, 0, 0, cv::INTER_AREA);
            bgs.push_back(b);
          }
        }
        if (bgs.empty()) throw std::runtime_error(bg_dir + ": no background photos of at least 200x200 (opencv-doc)");
        std::mt19937 place(11);
        sets.push_back({"frames " + std::to_string(canvas.width) + "x" + std::to_string(canvas.height), {}});
        for (size_t i = 0; i < windows.size(); ++i) {
          const Window& w = windows[i];
          cv::Mat frame = bgs[i % bgs.size()].clone();
          const cv::Size ws(std::min(w.rect.width, canvas.width), std::min(w.rect.height, canvas.height));
          const cv::Point at(static_cast<int>(place() % (canvas.width - ws.width + 1)),
                             static_cast<int>(place() % (canvas.height - ws.height + 1)));
          images[w.frame->path](cv::Rect(w.rect.tl(), ws)).copyTo(frame(cv::Rect(at, ws)));
          sets.back().second.push_back({frame, cv::Rect(at, ws), w.rect.tl() - at,
                                        (w.frame->gt[w.target].box - w.rect.tl() + at) & cv::Rect(at, ws)});
        }
      }
      nlohmann::json speed = nlohmann::json::array();
      nlohmann::json curves = nlohmann::json::array();
      for (const auto& [set_name, items] : sets) {
        const double n = static_cast<double>(items.size());
        if (dump.is_open())  // per window: its ranking and each object's own search in the ROI
          for (size_t i = 0; i < items.size(); ++i) {
            const SearchImage& si = items[i];
            const bench::GtInstance& t = windows[i].frame->gt[windows[i].target];
            nlohmann::json rec = {{"set", set_name}, {"window", i}, {"object", bench::lmoName(t.obj_id)},
                                  {"ranking", nlohmann::json::array()}, {"searches", nlohmann::json::array()}};
            for (const ObjectScore& o : ranker.rank(si.image, cv::Rect2d(si.target)))
              rec["ranking"].push_back({{"object", o.object}, {"score", o.score}});
            builder.setColorMaps(true);
            auto pyr = builder.build(si.image);
            for (int id = 0; id < static_cast<int>(model->objects.size()); ++id) {
              MatchOptions opt = options(threshold, threads);
              opt.objects = {id};
              opt.regions = {cv::Rect2d(si.target)};
              const std::vector<Match> dets = nms(matcher.match(*pyr, opt), nms_opt, model.get());
              double best = 0, best_iou = 0;
              bool tp = false;
              for (const Match& m : dets) {
                const double iou = boxIou(m.box, si.target);
                if (m.score > best) best = m.score, best_iou = iou;
                if (model->objects[id].name == bench::lmoName(t.obj_id) && boxIou(m.box + si.to_lmo, t.box) >= 0.5)
                  tp = true;
              }
              rec["searches"].push_back({{"object", model->objects[id].name}, {"detections", dets.size()},
                                         {"best", best}, {"best_roi_iou", best_iou}, {"found", tp}});
            }
            dump << rec.dump() << "\n";
          }
        if (dump.is_open()) continue;  // the records only, no timings
        for (int nthreads : {1, threads}) {
          cv::setNumThreads(nthreads);  // OpenCV's own threads too (the network, colour conversion, resizing)
          std::vector<std::vector<double>> ms(kModes);
          std::vector<double> objects(kModes, 0), templates(kModes, 0);
          std::vector<int> tp(kModes, 0), fp(kModes, 0), covered(kModes, 0);
          for (size_t i = 0; i < items.size(); ++i)
            for (int m = 0; m < kModes; ++m) {  // the modes in turns, image by image
              const Run r = search(items[i], static_cast<Mode>(m), threshold, nthreads);
              covered[m] += r.covered;
              ms[m].push_back(r.ms);
              objects[m] += r.objects;
              templates[m] += static_cast<double>(r.templates);
              score(windows[i], r, tp[m], fp[m]);
            }
          for (int m = 0; m < kModes; ++m) {
            const double recall = tp[m] / n, precision = tp[m] + fp[m] ? tp[m] / double(tp[m] + fp[m]) : 0;
            // Against `all` image by image (the modes ran in turns): the VM's drift cancels.
            std::vector<double> ratio;
            for (size_t i = 0; i < ms[m].size(); ++i) ratio.push_back(ms[kAll][i] / std::max(1e-6, ms[m][i]));
            const double speedup = bench::median(ratio);
            speed.push_back({{"set", set_name}, {"mode", mode_names[m]}, {"threads", nthreads}, {"threshold", threshold},
                             {"median_ms", bench::median(ms[m])}, {"mean_ms", mean(ms[m])},
                             {"speedup_vs_all", speedup},
                             {"objects_matched", objects[m] / n}, {"templates_matched", templates[m] / n},
                             {"recall", recall}, {"precision", precision},
                             {"f1", recall + precision > 0 ? 2 * recall * precision / (recall + precision) : 0}});
            if (m == kFirstConfidentProposals) {
              speed.back()["proposal_recall"] = covered[m] / n;
              std::fprintf(stderr, "%s: %s, %d thread%s, proposals hold %.3f of the targets\n", kTool, set_name.c_str(),
                           nthreads, nthreads == 1 ? "" : "s", covered[m] / n);
            }
            std::fprintf(stderr,
                         "%s: %s, %d thread%s, %-26s median %7.2f ms, mean %7.2f ms, x%.2f of all, objects %.2f, "
                         "templates %7.0f, recall %.3f, precision %.3f\n",
                         kTool, set_name.c_str(), nthreads, nthreads == 1 ? " " : "s", mode_names[m],
                         bench::median(ms[m]), mean(ms[m]), speedup, objects[m] / n, templates[m] / n, recall,
                         precision);
          }
        }
        if (set_name != "windows") continue;  // the F1 curves on the windows only (the frames add clutter, not insight)
        for (float thr : thresholds) {
          std::vector<int> tp(kModes, 0), fp(kModes, 0);
          std::vector<double> objects(kModes, 0);
          for (size_t i = 0; i < items.size(); ++i)
            for (int m = 0; m < kModes; ++m) {
              const Run r = search(items[i], static_cast<Mode>(m), thr, threads);
              objects[m] += r.objects;
              score(windows[i], r, tp[m], fp[m]);
            }
          for (int m = 0; m < kModes; ++m) {
            const double recall = tp[m] / n, precision = tp[m] + fp[m] ? tp[m] / double(tp[m] + fp[m]) : 0;
            const double f1 = recall + precision > 0 ? 2 * recall * precision / (recall + precision) : 0;
            curves.push_back({{"mode", mode_names[m]}, {"threshold", thr}, {"recall", recall},
                              {"precision", precision}, {"f1", f1}, {"objects_matched", objects[m] / n}});
            std::fprintf(stderr, "%s: threshold %.0f %-26s recall %.3f precision %.3f F1 %.3f objects %.2f\n", kTool,
                         thr, mode_names[m], recall, precision, f1, objects[m] / n);
          }
        }
      }
      summary["search"] = speed;

      // 3. The real LM-O frames, all eight objects in them, with the instances at least half
      // visible as regions (bbox_visib: what a detector or tracker upstream would hand dttrank).
      // Every region is ranked (the network's crop, as in 1.) and searched on its own.
      // Last, no regions given: the proposer's regions, ranked and searched the same way.
      enum RMode { rAll, rAllInRegions, rFirstUnranked, rFirstRanked, rFirstConfident, rRankedTop2, rProposals, rModes };
      const std::string rconfident = "first-match ranked, confidence " + fmt(confidence) + ", ROIs";
      const char* rnames[rModes] = {"all",         "all, ROIs", "first-match unranked, ROIs", "first-match ranked, ROIs",
                                    rconfident.c_str(), "ranked top-2, ROIs", proposed.c_str()};
      nlohmann::json regions_json = nlohmann::json::array();
      for (int nthreads : {1, threads}) {
        cv::setNumThreads(nthreads);
        std::vector<std::vector<double>> ms(rModes);
        std::vector<double> objects(rModes, 0);
        std::vector<int> tp(rModes, 0), fp(rModes, 0);
        int targets = 0, frames_used = 0, covered = 0;
        std::mt19937 order_rng(13);
        for (const bench::Frame& f : frames) {
          if (f.image_id == exclude) continue;
          std::vector<size_t> targets_here;
          for (size_t g = 0; g < f.gt.size(); ++g)
            if (f.gt[g].visib_fract >= 0.5 && model->findObject(bench::lmoName(f.gt[g].obj_id)) >= 0)
              targets_here.push_back(g);
          if (targets_here.empty()) continue;
          if (max_windows > 0 && frames_used >= std::max(1, max_windows / 6)) break;
          ++frames_used;
          targets += static_cast<int>(targets_here.size());
          const cv::Mat img = images.count(f.path) ? images[f.path] : cv::imread(f.path, cv::IMREAD_COLOR);
          for (int m = 0; m < rModes; ++m) {
            const auto t0 = Clock::now();
            MatchOptions opt = options(threshold, nthreads);
            std::vector<RegionRanking> rankings;
            std::vector<cv::Rect2d> boxes;
            for (size_t g : targets_here) boxes.push_back(cv::Rect2d(f.gt[g].box));
            if (m == rFirstRanked || m == rFirstConfident || m == rRankedTop2) {
              const auto ranked = ranker.rank(img, boxes);
              for (size_t i = 0; i < boxes.size(); ++i) rankings.push_back({boxes[i], ranked[i]});
              if (m == rRankedTop2)
                for (auto& r : rankings) trimRanking(r.objects, 2, 0);
              opt.search = m == rRankedTop2 ? SearchMode::Ranked : SearchMode::FirstMatch;
              if (m == rFirstConfident) opt.rank_confidence = confidence;
            } else if (m == rFirstUnranked) {
              for (const cv::Rect2d& b : boxes) rankings.push_back(shuffled(b, order_rng));
              opt.search = SearchMode::FirstMatch;
            } else if (m == rAllInRegions) {
              opt.regions = boxes;
            }
            builder.setColorMaps(true);
            MatchTimings mt;
            std::vector<Match> raw;
            if (m == rProposals) {
              const auto pyr = builder.build(img);
              std::vector<cv::Rect> target_boxes;
              for (size_t g : targets_here) target_boxes.push_back(f.gt[g].box);
              rankings = proposedRankings(img, *pyr, target_boxes, &covered, nthreads);
              opt.search = SearchMode::FirstMatch;
              opt.rank_confidence = confidence;
              raw = matchRanked(matcher, *pyr, opt, rankings, &mt);
            } else {
              raw = matchRanked(matcher, buildingSource(builder, img), img.size(), opt, rankings, &mt);
            }
            const std::vector<Match> dets = nms(raw, nms_opt, model.get());
            ms[m].push_back(msSince(t0));
            const int tried = m == rAll || m == rAllInRegions || m == rRankedTop2
                                  ? static_cast<int>(m == rRankedTop2 ? 2 * boxes.size() : model->objects.size())
                                  : mt.objects_tried;
            objects[m] += tried;
            // The targets found (their object, IoU >= 0.5); false positives as above.
            for (size_t g : targets_here)
              tp[m] += std::any_of(dets.begin(), dets.end(), [&](const Match& d) {
                return model->objects[d.object_id].name == bench::lmoName(f.gt[g].obj_id) &&
                       boxIou(d.box, f.gt[g].box) >= 0.5;
              });
            for (const Match& d : dets)
              fp[m] += std::none_of(f.gt.begin(), f.gt.end(), [&](const bench::GtInstance& g) {
                return model->objects[d.object_id].name == bench::lmoName(g.obj_id) && boxIou(d.box, g.box) >= 0.5;
              });
          }
        }
        for (int m = 0; m < rModes; ++m) {
          const double recall = tp[m] / double(std::max(1, targets));
          const double precision = tp[m] + fp[m] ? tp[m] / double(tp[m] + fp[m]) : 0;
          regions_json.push_back({{"mode", rnames[m]}, {"threads", nthreads}, {"frames", frames_used},
                                  {"targets", targets}, {"median_ms", bench::median(ms[m])}, {"mean_ms", mean(ms[m])},
                                  {"objects_matched_per_frame", objects[m] / std::max(1, frames_used)},
                                  {"recall", recall}, {"precision", precision},
                                  {"f1", recall + precision > 0 ? 2 * recall * precision / (recall + precision) : 0}});
          if (m == rProposals) {
            regions_json.back()["proposal_recall"] = covered / double(std::max(1, targets));
            std::fprintf(stderr, "%s: LM-O frames, %d thread%s, proposals hold %.3f of the targets\n", kTool, nthreads,
                         nthreads == 1 ? "" : "s", covered / double(std::max(1, targets)));
          }
          std::fprintf(stderr,
                       "%s: LM-O frames with regions, %d thread%s, %-26s median %7.2f ms, mean %7.2f ms, objects %.2f "
                       "a frame, recall %.3f, precision %.3f (%d frames, %d targets)\n",
                       kTool, nthreads, nthreads == 1 ? " " : "s", rnames[m], bench::median(ms[m]), mean(ms[m]),
                       objects[m] / std::max(1, frames_used), recall, precision, frames_used, targets);
        }
      }
      summary["lmo_frames_with_regions"] = regions_json;

      // 4. The proposals alone: the share of the targets that one of the first N regions holds
      // (inRegion), and what proposing costs (one thread), by the templates each object proposes
      // with (0 = all) and the threshold, on the LM-O frames (every well-visible instance) and on
      // the pasted frames (one instance each). The last row is the coarse pass of all templates.
      nlohmann::json sweep = nlohmann::json::array();
      cv::setNumThreads(1);
      struct Target {
        const cv::Mat* image;
        std::vector<cv::Rect> boxes;
      };
      std::vector<std::pair<std::string, std::vector<Target>>> psets(1);
      psets[0].first = "LM-O frames";
      for (const bench::Frame& f : frames) {
        if (f.image_id == exclude) continue;
        if (!images.count(f.path)) images[f.path] = cv::imread(f.path, cv::IMREAD_COLOR);
        Target t{&images[f.path], {}};
        for (const bench::GtInstance& g : f.gt)
          if (g.visib_fract >= 0.5 && model->findObject(bench::lmoName(g.obj_id)) >= 0) t.boxes.push_back(g.box);
        if (!t.boxes.empty()) psets[0].second.push_back(t);
      }
      for (const auto& [name, items] : sets)
        if (name != "windows") {
          psets.push_back({name, {}});
          for (const SearchImage& si : items) psets.back().second.push_back({&si.image, {si.target}});
        }
      struct Setting {
        int per_object;
        float threshold;
        bool coarse;
      };
      std::vector<Setting> settings;
      for (float thr : {70.0f, 80.0f})
        for (int per_object : {8, 16, 32, 64}) settings.push_back({per_object, thr, false});
      settings.push_back({0, threshold, true});
      const std::vector<int> firsts = {1, 2, 4, 8, 16};
      for (const Setting& st : settings) {
        ProposalOptions o = popt;
        o.templates_per_object = st.per_object;
        o.threshold = st.threshold;
        o.coarse = st.coarse;
        o.max_regions = 16;
        const RegionProposer p(*model, o);
        for (const auto& [name, items] : psets) {
          std::vector<int> held(firsts.size(), 0);
          std::vector<double> ms, count;
          int targets = 0;
          for (const Target& t : items) {
            builder.setColorMaps(true);
            const auto pyr = builder.build(*t.image);
            const auto t0 = Clock::now();
            const std::vector<Proposal> props = p.propose(*pyr);
            ms.push_back(msSince(t0));
            count.push_back(static_cast<double>(props.size()));
            for (const cv::Rect& b : t.boxes) {
              ++targets;
              for (size_t k = 0; k < firsts.size(); ++k)
                held[k] += std::any_of(props.begin(), props.begin() + std::min<size_t>(props.size(), firsts[k]),
                                       [&](const Proposal& q) { return inRegion(b, q.box); });
            }
          }
          nlohmann::json row = {{"set", name}, {"templates_per_object", st.per_object}, {"threshold", st.threshold},
                                {"coarse", st.coarse}, {"templates", p.model().templates.size()},
                                {"median_ms", bench::median(ms)}, {"mean_regions", mean(count)}, {"targets", targets}};
          std::string line;
          for (size_t k = 0; k < firsts.size(); ++k) {
            const double r = held[k] / double(std::max(1, targets));
            row["held_by_first_" + std::to_string(firsts[k])] = r;
            line += " " + std::to_string(firsts[k]) + ": " + fmt(std::round(r * 1000) / 1000);
          }
          sweep.push_back(row);
          std::fprintf(stderr,
                       "%s: proposals, %s, %s %d templates an object, threshold %.0f: %.2f ms (one thread), %.1f "
                       "regions, targets held by the first N:%s (%d targets)\n",
                       kTool, name.c_str(), st.coarse ? "coarse pass," : "", st.per_object, st.threshold,
                       bench::median(ms), mean(count), line.c_str(), targets);
        }
      }
      cv::setNumThreads(-1);
      summary["proposal_recall"] = sweep;
      summary["f1_curves"] = curves;
      summary["windows"] = windows.size();
    }
    std::cout << summary.dump(2) << std::endl;
    if (args.has("out")) std::ofstream(args.get("out")) << summary.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
  return cli::kOk;
}
