// Online learning rate (issue 13): milliseconds a frame of OnlineLearner::learn, LINE-2D and DTT,
// on a real clip (VOT ball1, 1280x720, the ground-truth polygons as regions), next to
// cv::linemod's addTemplate on the same frames and masks (its online learning step), in the same
// run. Two regimes: every frame kept (min-difference 0: the cost of a template) and the default
// 6 % rule (the cost a frame at camera rate). One thread, then all threads.
#include "stats.hpp"

#include "dtt/learn/negatives.hpp"
#include "dtt/online.hpp"
#include "dtt/regions.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd/linemod.hpp>
#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct Clip {
  std::vector<cv::Mat> frames, masks;
};

Clip loadClip(const std::string& seq, int count) {
  Clip c;
  const std::vector<dtt::Region> regions = dtt::loadRegions(seq + "/groundtruth.txt");
  for (int i = 0; i < count && i < static_cast<int>(regions.size()); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/imgs/%08d.jpg", i + 1);
    cv::Mat f = cv::imread(seq + name, cv::IMREAD_COLOR);
    if (f.empty()) throw std::runtime_error(seq + name + ": cannot read");
    c.masks.push_back(regions[i].mask(f.size()));
    c.frames.push_back(std::move(f));
  }
  return c;
}

struct Result {
  std::vector<double> ms;
  int kept = 0;
};

Result runOurs(const Clip& clip, float min_difference, std::shared_ptr<dtt::learn::TemplateRefiner> dtt) {
  dtt::OnlineOptions o;
  o.min_difference = min_difference;
  dtt::OnlineLearner l(dtt::Model(), "ball", o, dtt);
  Result r;
  for (size_t i = 0; i < clip.frames.size(); ++i) {
    const auto t0 = Clock::now();
    const dtt::OnlineStep s = l.learn(clip.frames[i], clip.masks[i], static_cast<int>(i));
    r.ms.push_back(msSince(t0));
    r.kept += s.outcome == dtt::OnlineStep::Kept;
  }
  return r;
}

// cv::linemod learns a template per call (no similarity rule): the every-frame regime. Given the
// whole frame it computes the whole frame's gradients; `crop` hands it the region's box grown by
// 16 pixels instead, as we do.
Result runLinemod(const Clip& clip, bool crop) {
  cv::Ptr<cv::linemod::Detector> det = cv::linemod::getDefaultLINE();
  Result r;
  for (size_t i = 0; i < clip.frames.size(); ++i) {
    const auto t0 = Clock::now();
    cv::Rect box(0, 0, clip.frames[i].cols, clip.frames[i].rows);
    if (crop) box = (cv::boundingRect(clip.masks[i]) + cv::Size(32, 32) - cv::Point(16, 16)) & box;
    const std::vector<cv::Mat> sources = {clip.frames[i](box)};
    r.kept += det->addTemplate(sources, "ball", clip.masks[i](box)) >= 0;
    r.ms.push_back(msSince(t0));
  }
  return r;
}

void report(const char* what, int threads, const Result& r, double peer_median) {
  const double med = dtt::bench::median(r.ms);
  double sum = 0;
  for (double m : r.ms) sum += m;
  char ratio[32] = "-";
  if (peer_median > 0) std::snprintf(ratio, sizeof ratio, "%.2fx", peer_median / med);
  std::printf("| %-34s | %7d | %5zu | %5d | %8.2f | %8.2f | %7.1f | %s |\n", what, threads, r.ms.size(), r.kept, med,
              sum / r.ms.size(), 1000.0 / med, ratio);
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = std::getenv("DTT_DATA") ? std::getenv("DTT_DATA") : DTT_DATA_DEFAULT;
  int frames = 105;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::puts("usage: dtt-bench-learn [--data DIR] [--frames N]\n"
                "  Online learning milliseconds a frame on DIR/vot/ball1 (default $DTT_DATA or the build's\n"
                "  data folder), LINE-2D and DTT, every frame kept and the 6 % rule, next to cv::linemod's\n"
                "  addTemplate on the same frames; one thread, then all.");
      return 0;
    }
    if (a == "--data" && i + 1 < argc) data = argv[++i];
    else if (a == "--frames" && i + 1 < argc) frames = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "dtt-bench-learn: unknown argument %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  try {
    const Clip clip = loadClip(data + "/vot/ball1", frames);
    const auto t_pool = Clock::now();
    auto refiner = std::make_shared<dtt::learn::TemplateRefiner>();
    std::string note;
    refiner->pool = dtt::learn::cachedNegativePool({dtt::learn::defaultNegativeFolder()}, dtt::Params(),
                                                   dtt::learn::NegativeOptions(), dtt::learn::defaultCacheFolder(),
                                                   nullptr, &note);
    refiner->backgrounds = dtt::learn::loadBackgrounds({dtt::learn::defaultNegativeFolder()});
    std::printf("clip: %zu frames of %dx%d; negative pool %zu windows (%s, %.1f s); %u hardware threads\n\n",
                clip.frames.size(), clip.frames[0].cols, clip.frames[0].rows, refiner->pool.windows.size(),
                note.c_str(), msSince(t_pool) / 1000, std::thread::hardware_concurrency());
    std::printf("| what | threads | frames | kept | median ms | mean ms | fps (median) | cv::linemod (crop) ms / ours |\n"
                "|---|---|---|---|---|---|---|---|\n");
    const int all = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    for (int threads : {1, all}) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
      cv::setNumThreads(threads);
      report("cv::linemod addTemplate, frame", threads, runLinemod(clip, false), 0);
      const Result peer = runLinemod(clip, true);
      const double pm = dtt::bench::median(peer.ms);
      report("cv::linemod addTemplate, crop (peer)", threads, peer, 0);
      report("line2d, every frame kept", threads, runOurs(clip, 0, nullptr), pm);
      report("line2d, 6 % rule", threads, runOurs(clip, 6, nullptr), pm);
      report("dtt, every frame kept", threads, runOurs(clip, 0, refiner), pm);
      report("dtt, 6 % rule", threads, runOurs(clip, 6, refiner), pm);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dtt-bench-learn: %s\n", e.what());
    return 1;
  }
  return 0;
}
