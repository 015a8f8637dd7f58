// Precise results on exact ground truth (issue 11):
//  warps: the training picture warped by known similarities (sub-pixel shifts, angles and scales
//         off the template grid), with and without noise; RMS position, angle and scale errors of
//         the best detection unrefined, refined fast and full, and of cv::linemod on the same
//         templates; milliseconds per refinement.
//  piles: the part pasted on the empty table at random poses (overlaps <= 30 %), lighting, blur,
//         noise; precision and recall at rotated-box IoU >= 0.5 for each NMS overlap measure,
//         with and without refinement.
#include "linemod_templates.hpp"
#include "stats.hpp"

#include "dtt/composites.hpp"
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/refine.hpp"
#include "dtt/train.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd/linemod.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>

namespace {

using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

struct Args {
  std::string image = "examples/data/pin/train.png";
  cv::Rect box;  // the part's box instead of the automatic mask
  std::string table_frames;  // folder of frames for the empty table (piles)
  int warps = 60, piles = 20;
  float threshold = 75;
  std::string json;
};

void usage() {
  std::puts(
      "usage: dtt-bench-refine [--image PNG [--box X,Y,W,H]] [--warps N] [--piles N] [--table DIR] [--threshold P] [--json FILE]\n"
      "  Learns the part in PNG (automatic mask, rotations 0:355:5, scales 0.8:1.2:0.1), then\n"
      "  warps: N random similarity warps, noise-free and at sigma 5; RMS errors of the best\n"
      "         detection unrefined, refine=fast, refine=full and cv::linemod (same templates)\n"
      "  piles: N composites of the part on the empty table of DIR's frames (default\n"
      "         $DTT_DATA/sbm/case5/test); precision/recall at rotated-box IoU >= 0.5\n"
      "  DTT_BENCH_VERBOSE=1 prints every warp's truth, start and result, and every pile detection;\n"
      "  DTT_BENCH_DUMP=DIR draws the first pile's truth and detections per variant (docs/figures).\n");
}

// Errors at the part's box centre. A result more than 5 px or 5 degrees off is a gross error
// (a wrong match, or a refinement that ran to another edge): counted, and left out of the RMS,
// which then measures precision; "all" RMS includes them.
struct Errors {
  std::vector<double> pos, ang, scale;          // within the gross bounds
  std::vector<double> pos_all, ang_all, scale_all;
  int missed = 0, gross = 0;
  void add(const dtt::Similarity2D& est, const dtt::Similarity2D& truth, cv::Point2f centre) {
    const cv::Point2d a = est.apply(cv::Point2d(centre)), b = truth.apply(cv::Point2d(centre));
    const double p = std::hypot(a.x - b.x, a.y - b.y), g = std::remainder(est.angle - truth.angle, 360.0),
                 s = est.scale / truth.scale - 1;
    pos_all.push_back(p);
    ang_all.push_back(g);
    scale_all.push_back(s);
    if (p > 5 || std::fabs(g) > 5) { ++gross; return; }
    pos.push_back(p);
    ang.push_back(g);
    scale.push_back(s);
  }
  static double rms(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x * x;
    return v.empty() ? 0 : std::sqrt(s / v.size());
  }
  nlohmann::json json() const {
    return {{"rms_px", rms(pos)}, {"rms_deg", rms(ang)}, {"rms_scale_pct", 100 * rms(scale)},
            {"rms_all_px", rms(pos_all)}, {"rms_all_deg", rms(ang_all)}, {"n", pos.size()}, {"gross", gross},
            {"missed", missed}};
  }
};

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) { std::fprintf(stderr, "dtt-bench-refine: %s needs a value\n", k.c_str()); std::exit(2); }
      return argv[++i];
    };
    if (k == "--help" || k == "-h") { usage(); return 0; }
    else if (k == "--image") a.image = next();
    else if (k == "--box") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%d,%d,%d,%d", &a.box.x, &a.box.y, &a.box.width, &a.box.height) != 4 || a.box.area() <= 0) {
        std::fprintf(stderr, "dtt-bench-refine: --box takes X,Y,W,H\n");
        return 2;
      }
    }
    else if (k == "--warps") a.warps = std::stoi(next());
    else if (k == "--piles") a.piles = std::stoi(next());
    else if (k == "--table") a.table_frames = next();
    else if (k == "--threshold") a.threshold = std::stof(next());
    else if (k == "--json") a.json = next();
    else { std::fprintf(stderr, "dtt-bench-refine: unknown option %s\n", k.c_str()); usage(); return 2; }
  }
  const cv::Mat image = cv::imread(a.image, cv::IMREAD_COLOR);
  if (image.empty()) { std::fprintf(stderr, "dtt-bench-refine: cannot read %s\n", a.image.c_str()); return 1; }
  cv::Mat mask;
  if (a.box.area() > 0) {
    mask = cv::Mat::zeros(image.size(), CV_8U);
    mask(a.box & cv::Rect(0, 0, image.cols, image.rows)).setTo(255);
  } else {
    mask = dtt::autoMask(image);
  }
  auto model = std::make_shared<dtt::Model>();
  const int obj = model->addObject("part", a.image);
  dtt::TrainOptions to;
  to.rotations = {0, 355, 5};
  to.scales = {0.8f, 1.2f, 0.1f};
  const auto t0 = Clock::now();
  dtt::trainFromImage(*model, obj, image, mask, to);
  std::fprintf(stderr, "learnt %zu templates in %.1f s\n", model->templates.size(), ms(t0, Clock::now()) / 1000);
  const dtt::ObjectShape& shape = model->shapes.at(0);
  const dtt::Matcher matcher(model);
  dtt::MatchOptions mo;
  mo.threshold = a.threshold;

  // cv::linemod on the same templates.
  cv::Ptr<cv::linemod::Detector> lm = cv::linemod::getDefaultLINE();
  for (const dtt::Template& t : model->templates) lm->addSyntheticTemplate(dtt::bench::toLinemod(t), "part");

  nlohmann::json out;
  const cv::Size frame_size(640, 480);
  std::mt19937_64 rng(20261216);
  std::uniform_real_distribution<double> U(0, 1);
  for (double sigma : {0.0, 5.0}) {
    Errors plain, fast, full, theirs;
    std::vector<double> t_fast, t_full;
    for (int i = 0; i < a.warps; ++i) {
      dtt::Similarity2D truth;
      truth.angle = -180 + 360 * U(rng);
      truth.scale = 0.85 + 0.3 * U(rng);
      truth.x = 320 + 40 * (U(rng) - 0.5);
      truth.y = 240 + 40 * (U(rng) - 0.5);
      cv::Mat frame = dtt::eval::warpPart(image, shape.origin, truth, frame_size);
      if (sigma > 0) frame = dtt::eval::addNoise(frame, sigma, 1000 + i);
      std::vector<dtt::Match> ms_ = matcher.detect(frame, mo);
      if (ms_.empty()) { ++plain.missed; ++fast.missed; ++full.missed; }
      else {
        const dtt::Match best = ms_.front();
        plain.add(best.placement, truth, shape.rbox.center);
        cv::Mat gray;
        cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
        dtt::Match m = best;
        auto c = Clock::now();
        const bool okf = dtt::refineMatch(gray, *model, m, dtt::RefineMode::Fast);
        t_fast.push_back(ms(c, Clock::now()));
        // A refinement that fails, or fails verification, drops the match in refineMatches.
        const float min_fit = dtt::RefineOptions().min_fit;
        if (okf && m.fit >= min_fit) fast.add(m.placement, truth, shape.rbox.center); else ++fast.missed;
        m = best;
        c = Clock::now();
        const bool okF = dtt::refineMatch(gray, *model, m, dtt::RefineMode::Full);
        t_full.push_back(ms(c, Clock::now()));
        if (okF && m.fit >= min_fit) full.add(m.placement, truth, shape.rbox.center); else ++full.missed;
        if (std::getenv("DTT_BENCH_VERBOSE") && okF)
          std::fprintf(stderr, "case %d: truth %.2f %.2f %.2f deg %.4f; start %.2f %.2f %.2f %.3f; full %.2f %.2f %.2f %.4f fit %.2f\n", i,
                       truth.x, truth.y, truth.angle, truth.scale, best.placement.x, best.placement.y, best.placement.angle,
                       best.placement.scale, m.placement.x, m.placement.y, m.placement.angle, m.placement.scale, m.fit);
      }
      std::vector<cv::linemod::Match> lms;
      lm->match({frame}, a.threshold, lms);
      if (lms.empty()) ++theirs.missed;
      else {
        const dtt::Template& t = model->templates.at(static_cast<size_t>(lms[0].template_id));
        dtt::Similarity2D s{lms[0].x + t.anchor.x, lms[0].y + t.anchor.y, t.rotation, t.scale};
        theirs.add(s, truth, shape.rbox.center);
      }
    }
    const std::string key = sigma > 0 ? "noise5" : "clean";
    out["warps"][key] = {{"unrefined", plain.json()}, {"fast", fast.json()}, {"full", full.json()},
                         {"linemod", theirs.json()}, {"fast_ms", dtt::bench::median(t_fast)},
                         {"full_ms", dtt::bench::median(t_full)}};
    std::printf("warps %-7s (n=%d)       RMS: %8s %8s %9s   gross  missed   RMS all: %7s %7s\n", key.c_str(), a.warps,
                "px", "deg", "scale %", "px", "deg");
    for (auto [name, e] : {std::pair<const char*, Errors*>{"unrefined", &plain}, {"fast", &fast}, {"full", &full},
                           {"cv::linemod", &theirs}})
      std::printf("    %-22s %8.4f %8.4f %9.4f %7d %7d %16.3f %7.3f\n", name, Errors::rms(e->pos), Errors::rms(e->ang),
                  100 * Errors::rms(e->scale), e->gross, e->missed, Errors::rms(e->pos_all), Errors::rms(e->ang_all));
    std::printf("    ms per refinement: fast %.3f, full %.3f (median)\n", dtt::bench::median(t_fast),
                dtt::bench::median(t_full));
  }

  if (a.piles > 0) {
    std::string dir = a.table_frames;
    if (dir.empty()) {
      const char* env = std::getenv("DTT_DATA");
      dir = std::string(env && *env ? env : "../shared/data") + "/sbm/case5/test";
    }
    std::vector<cv::Mat> frames;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".png" || e.path().extension() == ".jpg") {
        cv::Mat f = cv::imread(e.path().string(), cv::IMREAD_COLOR);
        if (!f.empty()) frames.push_back(f);
      }
    if (frames.empty()) { std::fprintf(stderr, "dtt-bench-refine: no frames in %s\n", dir.c_str()); return 1; }
    const cv::Mat table = dtt::eval::emptyBackground(frames);
    struct Variant { const char* name; dtt::NmsOverlap overlap; dtt::RefineMode refine; };
    const std::vector<Variant> variants = {{"box", dtt::NmsOverlap::Box, dtt::RefineMode::None},
                                           {"rbox", dtt::NmsOverlap::RotatedBox, dtt::RefineMode::None},
                                           {"mask", dtt::NmsOverlap::Mask, dtt::RefineMode::None},
                                           {"rbox+fast", dtt::NmsOverlap::RotatedBox, dtt::RefineMode::Fast},
                                           {"rbox+full", dtt::NmsOverlap::RotatedBox, dtt::RefineMode::Full},
                                           {"mask+full", dtt::NmsOverlap::Mask, dtt::RefineMode::Full}};
    std::vector<int> tp(variants.size(), 0), fp(variants.size(), 0);
    int gt = 0;
    for (int i = 0; i < a.piles; ++i) {
      dtt::eval::PileOptions po;
      po.seed = 100 + i;
      const dtt::eval::Pile pile = dtt::eval::makePile(image, mask, shape, table, po);
      gt += static_cast<int>(pile.parts.size());
      const std::vector<dtt::Match> raw = matcher.detect(pile.image, mo);
      for (size_t v = 0; v < variants.size(); ++v) {
        dtt::RefineOptions ro;
        ro.mode = variants[v].refine;
        std::vector<dtt::Match> ms_ = dtt::refineMatches(pile.image, *model, raw, ro);
        dtt::NmsOptions no;
        no.overlap = variants[v].overlap;
        ms_ = dtt::nms(ms_, no, model.get());
        if (std::getenv("DTT_BENCH_DUMP") && i == 0) {
          cv::Mat vis = pile.image.clone();
          cv::Point2f q[4];
          for (const auto& g : pile.parts) {
            g.rbox.points(q);
            for (int k = 0; k < 4; ++k) cv::line(vis, q[k], q[(k + 1) % 4], cv::Scalar(0, 200, 0), 1);
          }
          for (const dtt::Match& m : ms_) {
            m.rbox.points(q);
            for (int k = 0; k < 4; ++k) cv::line(vis, q[k], q[(k + 1) % 4], cv::Scalar(0, 0, 255), 1);
            cv::putText(vis, std::to_string(static_cast<int>(m.score)), m.rbox.center, cv::FONT_HERSHEY_PLAIN, 0.8, cv::Scalar(255, 0, 0));
          }
          cv::imwrite(std::string(std::getenv("DTT_BENCH_DUMP")) + "/pile-" + variants[v].name + ".png", vis);
        }
        std::vector<bool> used(pile.parts.size(), false);
        for (const dtt::Match& m : ms_) {
          int best = -1;
          float best_iou = 0.5f;
          for (size_t g = 0; g < pile.parts.size(); ++g)
            if (!used[g]) {
              const float iou = dtt::rotatedIou(m.rbox, pile.parts[g].rbox);
              if (iou >= best_iou) { best_iou = iou; best = static_cast<int>(g); }
            }
          if (best >= 0) { used[best] = true; ++tp[v]; } else ++fp[v];
          if (std::getenv("DTT_BENCH_VERBOSE") && variants[v].refine == dtt::RefineMode::Full)
            std::fprintf(stderr, "%s %s score %.1f fit %.2f refined %d\n", variants[v].name, best >= 0 ? "TP" : "FP", m.score, m.fit, m.refined);
        }
      }
    }
    std::printf("piles (n=%d, %d parts, threshold %.0f)  precision  recall\n", a.piles, gt, a.threshold);
    for (size_t v = 0; v < variants.size(); ++v) {
      const double p = tp[v] + fp[v] ? static_cast<double>(tp[v]) / (tp[v] + fp[v]) : 0, r = gt ? static_cast<double>(tp[v]) / gt : 0;
      std::printf("    %-12s %9.3f %7.3f\n", variants[v].name, p, r);
      out["piles"][variants[v].name] = {{"precision", p}, {"recall", r}, {"tp", tp[v]}, {"fp", fp[v]}, {"parts", gt}};
    }
  }
  if (!a.json.empty()) std::ofstream(a.json) << out.dump(2) << "\n";
  return 0;
}
