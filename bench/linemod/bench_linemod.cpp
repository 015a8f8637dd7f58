// Same templates, same frame: gst-dtt's matcher against OpenCV contrib's cv::linemod (LINE-2D).
// Templates are cut from LM-O frames at their ground-truth boxes (with in-plane rotations) and fed
// feature for feature to both engines; timing uses one held-out frame, recall all held-out frames.
#include "lmo_data.hpp"
#include "linemod_templates.hpp"
#include "stats.hpp"
#include "lmo_templates.hpp"

#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/simd.hpp"
#include "dtt/train.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/rgbd/linemod.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

namespace {

using dtt::bench::median;
using dtt::bench::parseCounts;
using Clock = std::chrono::steady_clock;

double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

template <typename F>
double timeMedian(int repeat, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < repeat; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(ms(a, Clock::now()));
  }
  return median(t);
}

struct Found {
  int hits = 0, total = 0;
  size_t detections = 0;
};

// An instance counts as recalled when some detection of its object overlaps it with IoU >= 0.5.
void score(const dtt::bench::Frame& f, const std::vector<std::pair<int, cv::Rect>>& dets, Found& out) {
  for (const auto& g : f.gt) {
    if (g.visib_fract < 0.5) continue;
    ++out.total;
    for (const auto& d : dets)
      if (d.first == g.obj_id && dtt::iou(d.second, g.box) >= 0.5f) { ++out.hits; break; }
  }
  out.detections += dets.size();
}

}  // namespace

static int run(int argc, char** argv) {
  std::string data, json_out, save_prefix;
  std::vector<int> counts = {1000, 3000, 10000, 30000};
  float threshold = 80;
  float coarse = -1;  // automatic
  float margin = dtt::MatchOptions().grid_margin;
  int blur = -1;  // our blur kernel; default: the engine's
  int test_every = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) { std::fprintf(stderr, "%s needs a value\n", a.c_str()); std::exit(2); }
      return argv[++i];
    };
    if (a == "--data") data = next();
    else if (a == "--counts") counts = parseCounts(next());
    else if (a == "--threshold") threshold = std::stof(next());
    else if (a == "--coarse-threshold") coarse = std::stof(next());
    else if (a == "--grid-margin") margin = std::stof(next());
    else if (a == "--blur") blur = std::stoi(next());
    else if (a == "--test-every") test_every = std::stoi(next());
    else if (a == "--json") json_out = next();
    else if (a == "--save-models") save_prefix = next();
    else if (a == "--help" || a == "-h") {
      std::printf("Usage: bench-linemod [--data DIR] [--counts 1000,3000,10000,30000] [--threshold PCT]\n"
                  "                     [--coarse-threshold PCT (default: automatic)] [--grid-margin PTS] [--blur K]\n"
                  "                     [--test-every K] [--json FILE] [--save-models PREFIX]\n"
                  "Times gst-dtt and cv::linemod with the same templates on an LM-O frame (one thread),\n"
                  "and their recall on every K-th frame (held out from template cutting).\n"
                  "--save-models writes each count's templates to PREFIX-N.dttm (for profiling).\n");
      return 0;
    } else {
      std::fprintf(stderr, "unknown argument %s (try --help)\n", a.c_str());
      return 2;
    }
  }
  cv::setNumThreads(1);
  std::vector<dtt::bench::Frame> frames;
  try {
    frames = dtt::bench::loadLmoScene(dtt::bench::dataDir(data));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-linemod: %s\n", e.what());
    return 1;
  }
  std::vector<dtt::bench::Frame> test, pool;
  for (size_t i = 0; i < frames.size(); ++i) (i % test_every == 0 ? test : pool).push_back(frames[i]);
  const int max_count = *std::max_element(counts.begin(), counts.end());

  // Templates from the pool frames' well-visible instances, rotated in-plane until there are enough.
  dtt::Model model;
  model.params.T = {5, 8};  // cv::linemod's getDefaultLINE pyramid
  if (blur >= 0) model.params.blur_ksize = blur;
  const auto t_train = Clock::now();
  dtt::bench::cutLmoTemplates(model, pool, max_count);
  int instances = 0;
  for (const auto& f : pool)
    for (const auto& g : f.gt) instances += g.visib_fract >= 0.5 && g.box.width >= 16 && g.box.height >= 16;
  std::fprintf(stderr, "cut %zu templates from %d instances in %zu frames (%.1f s)\n", model.templates.size(),
               instances, pool.size(), ms(t_train, Clock::now()) / 1000);
  std::vector<int> order(model.templates.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), std::mt19937(1));

  const cv::Mat timing_frame = cv::imread(test[0].path, cv::IMREAD_COLOR);
  std::vector<cv::Mat> test_images;
  for (const auto& f : test) test_images.push_back(cv::imread(f.path, cv::IMREAD_COLOR));

  nlohmann::json report = {{"frame", test[0].path}, {"threshold", threshold}, {"coarse_threshold", coarse}, {"grid_margin", margin}, {"blur", model.params.blur_ksize}, {"simd", dtt::simd::name(dtt::simd::active())},
                           {"test_frames", test.size()}, {"rows", nlohmann::json::array()}};

  // Preprocessing alone: our pyramid against cv::linemod's match with no templates.
  {
    dtt::PyramidBuilder b(model.params);
    const double ours = timeMedian(50, [&] { b.build(timing_frame); });
    dtt::PyramidBuilder b48(dtt::Params{});
    const double ours48 = timeMedian(50, [&] { b48.build(timing_frame); });
    cv::Ptr<cv::linemod::Detector> empty = cv::linemod::getDefaultLINE();
    std::vector<cv::linemod::Match> none;
    const double lm = timeMedian(20, [&] { empty->match({timing_frame}, threshold, none); });
    std::printf("preprocessing (VGA, one thread): gst-dtt %.2f ms (T 5,8), %.2f ms (T 4,8); cv::linemod %.2f ms\n",
                ours, ours48, lm);
    report["preprocessing_ms"] = {{"gst-dtt_T58", ours}, {"gst-dtt_T48", ours48}, {"linemod", lm}};
    nlohmann::json per_level;
    for (auto level : {dtt::simd::Level::Scalar, dtt::simd::Level::SSE, dtt::simd::Level::AVX2}) {
      if (level > dtt::simd::detected()) continue;
      dtt::simd::setActive(level);
      dtt::PyramidBuilder bl(model.params);
      per_level[dtt::simd::name(level)] = timeMedian(30, [&] { bl.build(timing_frame); });
    }
    dtt::simd::setActive(dtt::simd::detected());
    report["preprocessing_ms_by_simd"] = per_level;
  }

  std::printf("\n| templates | gst-dtt 1 thread ms | of which matching | gst-dtt 2 threads ms | cv::linemod ms | speed-up (1 thread) |"
              " recall gst-dtt | recall linemod | detections/frame gst-dtt | linemod |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int n : counts) {
    if (n > static_cast<int>(order.size())) n = static_cast<int>(order.size());
    auto sub = std::make_shared<dtt::Model>();
    sub->params = model.params;
    sub->objects = model.objects;
    sub->shapes = model.shapes;
    cv::Ptr<cv::linemod::Detector> lm = cv::linemod::getDefaultLINE();
    for (int i = 0; i < n; ++i) {
      const dtt::Template& t = model.templates[order[i]];
      sub->addTemplate(t);
      lm->addSyntheticTemplate(dtt::bench::toLinemod(t), model.objects[t.object_id].name);
    }
    if (!save_prefix.empty()) dtt::saveModel(*sub, save_prefix + "-" + std::to_string(n) + ".dttm");
    const dtt::Matcher matcher(sub);
    dtt::PyramidBuilder builder(sub->params);
    const int repeat = n <= 3000 ? 15 : 5;
    dtt::MatchOptions o1;
    o1.threshold = threshold;
    o1.coarse_threshold = coarse;
    o1.grid_margin = margin;
    dtt::MatchOptions o2 = o1;
    o2.threads = 2;
    // One thread: the two engines in turns, so the machine's bursts of noise hit both alike; the
    // speed-up is the median of the per-turn ratios.
    std::vector<cv::linemod::Match> lm_matches;
    std::vector<double> t_ours, t_theirs, ratios;
    for (int r = 0; r < repeat; ++r) {
      auto a = Clock::now();
      matcher.match(*builder.build(timing_frame), o1);
      t_ours.push_back(ms(a, Clock::now()));
      a = Clock::now();
      lm->match({timing_frame}, threshold, lm_matches);
      t_theirs.push_back(ms(a, Clock::now()));
      ratios.push_back(t_theirs.back() / t_ours.back());
    }
    const double ours1 = median(t_ours), theirs = median(t_theirs), speedup = median(ratios);
    const auto pyr_timing = builder.build(timing_frame);
    const double match1 = timeMedian(repeat, [&] { matcher.match(*pyr_timing, o1); });
    const double ours2 = timeMedian(repeat, [&] { matcher.match(*builder.build(timing_frame), o2); });

    Found fo, fl;
    for (size_t k = 0; k < test.size(); ++k) {
      // cv::linemod knows only the template's extent, so both engines are scored by that box.
      std::vector<std::pair<int, cv::Rect>> d_ours, d_lm;
      for (const dtt::Match& m : matcher.match(*builder.build(test_images[k]), o1)) {
        const dtt::TemplateLevel& l0 = sub->templates[m.template_id].levels[0];
        d_ours.emplace_back(std::stoi(sub->objects[m.object_id].name), cv::Rect(m.x, m.y, l0.width, l0.height));
      }
      lm->match({test_images[k]}, threshold, lm_matches);
      for (const auto& m : lm_matches) {
        const auto& tl = lm->getTemplates(m.class_id, m.template_id);
        d_lm.emplace_back(std::stoi(m.class_id), cv::Rect(m.x, m.y, tl[0].width, tl[0].height));
      }
      score(test[k], d_ours, fo);
      score(test[k], d_lm, fl);
    }
    const double ro = fo.total ? double(fo.hits) / fo.total : 0, rl = fl.total ? double(fl.hits) / fl.total : 0;
    std::printf("| %d | %.1f | %.1f | %.1f | %.1f | %.1fx | %.3f | %.3f | %.0f | %.0f |\n", n, ours1, match1, ours2, theirs,
                speedup, ro, rl, double(fo.detections) / test.size(), double(fl.detections) / test.size());
    std::fflush(stdout);
    report["rows"].push_back({{"templates", n}, {"gst-dtt_ms_1thread", ours1}, {"gst-dtt_matching_ms_1thread", match1}, {"gst-dtt_ms_2threads", ours2},
                              {"linemod_ms", theirs}, {"speedup_1thread", speedup}, {"recall_gst-dtt", ro},
                              {"recall_linemod", rl}, {"instances", fo.total},
                              {"detections_per_frame_gst-dtt", double(fo.detections) / test.size()},
                              {"detections_per_frame_linemod", double(fl.detections) / test.size()}});
  }
  if (!json_out.empty()) {
    std::ofstream(json_out) << report.dump(2) << "\n";
  }
  return 0;
}

// Whatever goes wrong after the arguments (an unwritable --save-models folder, an unreadable
// frame), a message and exit code 1, not an abort.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-linemod: %s\n", e.what());
    return 1;
  }
}
