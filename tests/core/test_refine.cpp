// Sub-pixel refinement (dtt/refine.hpp) on exact similarity warps of the real pin picture
// (examples/data/pin/train.png warped by dtt/composites.hpp's warpPart, so the truth is known to
// the bit): convergence from the template grid's worst case, detection + refinement end to end,
// verification, and the failure paths. These tests FAIL when the picture is missing.
#include "dtt/composites.hpp"
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/refine.hpp"
#include "dtt/shape.hpp"
#include "dtt/train.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

namespace {

const std::string kPin = std::string(DTT_SOURCE_ROOT) + "/examples/data/pin/train.png";
const cv::Size kFrame(480, 360);

// The pin learnt once for the whole suite as examples/demo.sh learns it: automatic mask,
// rotations 0:355:5, scales 0.8:1.2:0.1, default parameters (T = 4, 8).
class PinRefine : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    image_ = cv::imread(kPin, cv::IMREAD_COLOR);
    if (image_.empty()) return;
    mask_ = dtt::autoMask(image_);
    model_ = std::make_shared<dtt::Model>();
    const int obj = model_->addObject("pin", kPin);
    dtt::TrainOptions to;
    to.rotations = {0, 355, 5};
    to.scales = {0.8f, 1.2f, 0.1f};
    const auto t0 = std::chrono::steady_clock::now();
    dtt::trainFromImage(*model_, obj, image_, mask_, to);
    std::printf("pin: %zu templates, %zu shape edge points, %zu outline points, learnt in %.1f s\n",
                model_->templates.size(), model_->shapes.at(0).edges.size(), model_->shapes.at(0).outline.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  static void TearDownTestSuite() { model_.reset(); }
  void SetUp() override {
    ASSERT_FALSE(image_.empty()) << "cannot read " << kPin << ": the bundled training picture is missing";
    ASSERT_EQ(model_->shapes.size(), 1u) << "trainFromImage must push one shape per call";
    for (const dtt::Template& t : model_->templates) ASSERT_EQ(t.shape_id, 0) << "template " << t.id;
  }

  static const dtt::ObjectShape& shape() { return model_->shapes[0]; }
  static cv::Mat gray(const cv::Mat& bgr) {
    cv::Mat g;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    return g;
  }

  static cv::Mat image_, mask_;
  static std::shared_ptr<dtt::Model> model_;
};

cv::Mat PinRefine::image_, PinRefine::mask_;
std::shared_ptr<dtt::Model> PinRefine::model_;

// How far an estimate is from the truth: position at the part's centre (the shape's box centre)
// and at its origin, the angle and the relative scale.
struct Error {
  double centre_px = 0, origin_px = 0, deg = 0, scale_pct = 0;
  void worst(const Error& e) {
    centre_px = std::max(centre_px, e.centre_px);
    origin_px = std::max(origin_px, e.origin_px);
    deg = std::max(deg, e.deg);
    scale_pct = std::max(scale_pct, e.scale_pct);
  }
};

Error errorOf(const dtt::Similarity2D& est, const dtt::Similarity2D& truth, const dtt::ObjectShape& shape) {
  const cv::Point2d c(shape.rbox.center);
  const cv::Point2d a = est.apply(c), b = truth.apply(c);
  Error e;
  e.centre_px = std::hypot(a.x - b.x, a.y - b.y);
  e.origin_px = std::hypot(est.x - truth.x, est.y - truth.y);
  e.deg = std::fabs(std::remainder(est.angle - truth.angle, 360.0));
  e.scale_pct = 100 * std::fabs(est.scale / truth.scale - 1);
  return e;
}

// A match of template `tid` with its level-0 origin at (x, y), placed as the matcher places it.
dtt::Match matchOf(const dtt::Model& model, int tid, int x, int y) {
  dtt::Match m;
  m.template_id = tid;
  m.object_id = model.templates.at(tid).object_id;
  m.x = x;
  m.y = y;
  m.score = 90;
  m.box = model.templates[tid].box + cv::Point(x, y);
  dtt::placeMatch(model, m);
  return m;
}

// Every field of a match, for "left unchanged".
void expectSameMatch(const dtt::Match& a, const dtt::Match& b) {
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.template_id, b.template_id);
  EXPECT_EQ(a.object_id, b.object_id);
  EXPECT_EQ(a.box, b.box);
  EXPECT_EQ(a.rbox.center, b.rbox.center);
  EXPECT_EQ(a.rbox.size, b.rbox.size);
  EXPECT_EQ(a.rbox.angle, b.rbox.angle);
  EXPECT_EQ(a.placed, b.placed);
  EXPECT_EQ(a.placement.x, b.placement.x);
  EXPECT_EQ(a.placement.y, b.placement.y);
  EXPECT_EQ(a.placement.angle, b.placement.angle);
  EXPECT_EQ(a.placement.scale, b.placement.scale);
  EXPECT_EQ(a.refined, b.refined);
  EXPECT_EQ(a.fit, b.fit);
}

// The template nearest a placement (angle, then scale).
int nearestTemplate(const dtt::Model& model, const dtt::Similarity2D& s) {
  int best = -1;
  double best_d = 1e9;
  for (const dtt::Template& t : model.templates) {
    const double d = std::fabs(std::remainder(t.rotation - s.angle, 360.0)) / 5.0 + std::fabs(std::log(t.scale / s.scale)) / 0.1;
    if (d < best_d) { best_d = d; best = t.id; }
  }
  return best;
}

// The grid's worst case: the truth lies half a rotation step (2.5 deg), half a spreading cell
// (T[0] / 2 px in x and in y) and half a scale step (5 %) off the template the match names, so the
// template's own placement (templatePlacement) is off by all three at once. Eight truths from a
// fixed seed (templates spread over angle and scale, every sign combination), each clean and under
// sigma-5 noise. Full: 0.1 px, 0.1 deg, 0.2 %; Fast: 0.5 px, 0.5 deg, 1 %.
TEST_F(PinRefine, ConvergesFromTheGridsWorstCase) {
  const dtt::Model& model = *model_;
  const double half_cell = model.params.T[0] / 2.0;
  std::mt19937 rng(20261216);
  Error worst_full, worst_fast;
  for (int k = 0; k < 8; ++k) {
    const int tid = static_cast<int>(rng() % model.templates.size());
    const dtt::Template& t = model.templates[tid];
    const int sx = (k & 1) ? 1 : -1, sy = (k & 2) ? 1 : -1, sa = (k & 4) ? 1 : -1;
    // Half a step up or down, keeping the truth's scale inside the trained range.
    const int ss = t.scale > 1.15f ? -1 : t.scale < 0.85f ? 1 : ((k % 3) ? 1 : -1);
    // The template's origin such that the part lies near the frame's centre.
    const int x = kFrame.width / 2 - static_cast<int>(std::lround(t.anchor.x)) + static_cast<int>(rng() % 9) - 4;
    const int y = kFrame.height / 2 - static_cast<int>(std::lround(t.anchor.y)) + static_cast<int>(rng() % 9) - 4;
    const dtt::Match start = matchOf(model, tid, x, y);
    ASSERT_TRUE(start.placed);
    dtt::Similarity2D truth = start.placement;
    truth.x += sx * half_cell;
    truth.y += sy * half_cell;
    truth.angle += sa * 2.5;
    truth.scale *= 1 + ss * 0.05;
    const cv::Mat clean = dtt::eval::warpPart(image_, shape().origin, truth, kFrame);
    for (double sigma : {0.0, 5.0}) {
      const cv::Mat frame = gray(sigma > 0 ? dtt::eval::addNoise(clean, sigma, 77 + k) : clean);
      const Error e0 = errorOf(start.placement, truth, shape());
      for (dtt::RefineMode mode : {dtt::RefineMode::Full, dtt::RefineMode::Fast}) {
        SCOPED_TRACE("truth " + std::to_string(k) + " (template " + std::to_string(tid) + "), sigma " +
                     std::to_string(sigma) + ", " + dtt::refineModeName(mode));
        dtt::Match m = start;
        ASSERT_TRUE(dtt::refineMatch(frame, model, m, mode));
        EXPECT_TRUE(m.refined);
        EXPECT_TRUE(m.placed);
        EXPECT_GT(m.fit, 0.8f);
        EXPECT_EQ(m.template_id, start.template_id);
        EXPECT_EQ(m.x, start.x) << "refinement moves the placement, not the template's grid position";
        // The boxes follow the refined placement.
        const cv::RotatedRect rb = dtt::placeBox(shape(), m.placement);
        EXPECT_EQ(m.rbox.center, rb.center);
        EXPECT_EQ(m.rbox.angle, rb.angle);
        EXPECT_EQ(m.box, cv::boundingRect(dtt::placeOutline(shape(), m.placement)));
        const Error e = errorOf(m.placement, truth, shape());
        std::printf("truth %d tpl %3d (rot %5.1f scale %.1f) sigma %.0f %-4s: start %.2f px %.2f deg %.1f %% -> "
                    "%.4f px (origin %.4f) %.4f deg %.4f %% fit %.3f\n",
                    k, tid, t.rotation, t.scale, sigma, dtt::refineModeName(mode), e0.centre_px, e0.deg, e0.scale_pct,
                    e.centre_px, e.origin_px, e.deg, e.scale_pct, m.fit);
        const bool full = mode == dtt::RefineMode::Full;
        EXPECT_LT(e.centre_px, full ? 0.1 : 0.5);
        EXPECT_LT(e.origin_px, full ? 0.1 : 0.5);
        EXPECT_LT(e.deg, full ? 0.1 : 0.5);
        EXPECT_LT(e.scale_pct, full ? 0.2 : 1.0);
        (full ? worst_full : worst_fast).worst(e);
      }
    }
  }
  std::printf("worst of 16: full %.4f px (origin %.4f) %.4f deg %.4f %%; fast %.4f px (origin %.4f) %.4f deg %.4f %%\n",
              worst_full.centre_px, worst_full.origin_px, worst_full.deg, worst_full.scale_pct, worst_fast.centre_px,
              worst_fast.origin_px, worst_fast.deg, worst_fast.scale_pct);
}

// A second pass starts from the placement it is given (m.placed), not the template's: refining a
// refined match again stays where it is.
TEST_F(PinRefine, ASecondPassStaysPut) {
  const dtt::Similarity2D truth{241.3, 178.6, 63.7, 1.07};
  const cv::Mat frame = gray(dtt::eval::warpPart(image_, shape().origin, truth, kFrame));
  const int tid = nearestTemplate(*model_, truth);
  const dtt::Template& t = model_->templates[tid];
  dtt::Match m = matchOf(*model_, tid, static_cast<int>(std::lround(truth.x - t.anchor.x)) + 1,
                         static_cast<int>(std::lround(truth.y - t.anchor.y)) - 1);
  ASSERT_TRUE(dtt::refineMatch(frame, *model_, m, dtt::RefineMode::Full));
  const dtt::Similarity2D first = m.placement;
  EXPECT_LT(errorOf(first, truth, shape()).centre_px, 0.1);
  ASSERT_TRUE(dtt::refineMatch(frame, *model_, m, dtt::RefineMode::Full));
  const Error again = errorOf(m.placement, first, shape());
  EXPECT_LT(again.centre_px, 0.01);
  EXPECT_LT(again.deg, 0.01);
  EXPECT_LT(again.scale_pct, 0.02);
}

// Where refinement cannot work it says so and leaves the match alone; nothing crashes.
TEST_F(PinRefine, FailsCleanlyAndLeavesTheMatchUnchanged) {
  const dtt::Similarity2D truth{240.0, 180.0, 20.0, 1.0};
  const cv::Mat bgr = dtt::eval::warpPart(image_, shape().origin, truth, kFrame);
  const cv::Mat frame = gray(bgr);
  const int tid = nearestTemplate(*model_, truth);
  const dtt::Template& t = model_->templates[tid];
  const dtt::Match good = matchOf(*model_, tid, static_cast<int>(std::lround(truth.x - t.anchor.x)),
                                  static_cast<int>(std::lround(truth.y - t.anchor.y)));
  ASSERT_TRUE(good.placed);
  {  // sanity: the same match refines on the frame
    dtt::Match m = good;
    ASSERT_TRUE(dtt::refineMatch(frame, *model_, m, dtt::RefineMode::Full));
  }
  auto expectRefused = [&](const cv::Mat& f, const dtt::Model& model, const dtt::Match& in, dtt::RefineMode mode,
                           const char* what) {
    SCOPED_TRACE(what);
    dtt::Match m = in;
    EXPECT_FALSE(dtt::refineMatch(f, model, m, mode));
    expectSameMatch(m, in);
  };
  expectRefused(frame, *model_, good, dtt::RefineMode::None, "mode none");
  expectRefused(cv::Mat(), *model_, good, dtt::RefineMode::Full, "empty frame");
  expectRefused(cv::Mat(), *model_, good, dtt::RefineMode::Fast, "empty frame, fast");
  expectRefused(bgr, *model_, good, dtt::RefineMode::Full, "a BGR frame (refineMatch takes grey)");
  const cv::Mat blank(kFrame, CV_8U, cv::Scalar(128));
  expectRefused(blank, *model_, good, dtt::RefineMode::Full, "blank frame");
  expectRefused(blank, *model_, good, dtt::RefineMode::Fast, "blank frame, fast");
  // The part elsewhere: the match points at empty table.
  const cv::Mat away = gray(dtt::eval::warpPart(image_, shape().origin, dtt::Similarity2D{90, 60, 20, 0.5}, kFrame));
  dtt::Match elsewhere = good;
  elsewhere.x += 150;
  elsewhere.y += 90;
  dtt::placeMatch(*model_, elsewhere);
  expectRefused(away, *model_, elsewhere, dtt::RefineMode::Full, "part not where the match is");
  // A match entirely outside the frame, and one hanging over its corner.
  dtt::Match outside = good;
  outside.x = 5000;
  outside.y = -3000;
  dtt::placeMatch(*model_, outside);
  expectRefused(frame, *model_, outside, dtt::RefineMode::Full, "outside the frame");
  dtt::Match corner = good;
  corner.x = -static_cast<int>(t.anchor.x) - 10;
  corner.y = -static_cast<int>(t.anchor.y) - 10;
  dtt::placeMatch(*model_, corner);
  {
    dtt::Match m = corner;
    const bool ok = dtt::refineMatch(blank, *model_, m, dtt::RefineMode::Full);  // must not crash
    EXPECT_FALSE(ok);
  }
  // Templates without a shape, and template ids the model lacks.
  dtt::Model shapeless = *model_;
  shapeless.templates[tid].shape_id = -1;
  dtt::Match plain = good;
  dtt::placeMatch(shapeless, plain);
  EXPECT_FALSE(plain.placed);
  expectRefused(frame, shapeless, plain, dtt::RefineMode::Full, "template without a shape");
  expectRefused(frame, shapeless, good, dtt::RefineMode::Full, "template without a shape (match placed before)");
  for (int bad : {-1, static_cast<int>(model_->templates.size()), 1 << 30}) {
    dtt::Match m = good;
    m.template_id = bad;
    expectRefused(frame, *model_, m, dtt::RefineMode::Full, "template id out of range");
  }
  // A model whose shape has too few edge points to fit.
  dtt::Model few = *model_;
  few.shapes[0].edges.resize(5);
  expectRefused(frame, few, good, dtt::RefineMode::Full, "shape with 5 edge points");
}

// The matcher, then refineMatches (duplicates dropped, refined, verified): the best detection is
// within 0.1 px and 0.1 deg of the truth, at truths off every grid (sub-pixel position, angle and
// scale between the templates').
TEST_F(PinRefine, DetectThenRefineEndToEnd) {
  const dtt::Matcher matcher(model_);
  dtt::MatchOptions mo;
  mo.threshold = 75;
  const std::vector<std::pair<dtt::Similarity2D, double>> cases = {
      {{243.37, 171.81, 37.3, 0.97}, 0.0}, {{228.62, 190.15, -121.8, 1.13}, 5.0}, {{251.09, 183.44, 177.6, 0.86}, 5.0}};
  for (const auto& [truth, sigma] : cases) {
    SCOPED_TRACE("truth angle " + std::to_string(truth.angle) + ", sigma " + std::to_string(sigma));
    cv::Mat frame = dtt::eval::warpPart(image_, shape().origin, truth, kFrame);
    if (sigma > 0) frame = dtt::eval::addNoise(frame, sigma, 5);
    const std::vector<dtt::Match> raw = matcher.detect(frame, mo);
    ASSERT_FALSE(raw.empty());
    EXPECT_TRUE(raw.front().placed) << "the matcher places matches of templates with a shape";
    dtt::RefineOptions ro;
    ro.mode = dtt::RefineMode::Full;
    const std::vector<dtt::Match> refined = dtt::refineMatches(frame, *model_, raw, ro);
    for (const dtt::Match& r : refined) {
      const Error er = errorOf(r.placement, truth, shape());
      std::printf("  kept: score %.1f template %d fit %.3f, %.3f px %.3f deg from the truth\n", r.score, r.template_id,
                  r.fit, er.centre_px, er.deg);
    }
    // One part in the frame: after NMS on the refined rotated boxes (the pipeline's next step), one
    // detection. (refineMatches itself may keep partial matches sliding along the pin whose fit
    // passes min_fit; they overlap the true one.)
    dtt::NmsOptions no;
    no.overlap = dtt::NmsOverlap::RotatedBox;
    const std::vector<dtt::Match> final_ = dtt::nms(refined, no);
    ASSERT_EQ(final_.size(), 1u);
    EXPECT_EQ(final_[0].score, refined.front().score);
    const dtt::Match& best = refined.front();
    EXPECT_TRUE(best.refined);
    EXPECT_GT(best.fit, 0.8f);
    const Error e0 = errorOf(raw.front().placement, truth, shape());
    const Error e = errorOf(best.placement, truth, shape());
    std::printf("detect: %zu raw, %zu after refineMatches; best unrefined %.3f px %.3f deg -> refined %.4f px "
                "(origin %.4f) %.4f deg %.4f %% fit %.3f\n",
                raw.size(), refined.size(), e0.centre_px, e0.deg, e.centre_px, e.origin_px, e.deg, e.scale_pct, best.fit);
    EXPECT_LT(e.centre_px, 0.1);
    EXPECT_LT(e.origin_px, 0.1);
    EXPECT_LT(e.deg, 0.1);
    EXPECT_LT(e.scale_pct, 0.2);
    // Best score first; every kept match was refined and verified.
    for (size_t i = 0; i < refined.size(); ++i) {
      EXPECT_TRUE(refined[i].refined) << i;
      EXPECT_GE(refined[i].fit, ro.min_fit) << i;
      if (i > 0) {
        EXPECT_LE(refined[i].score, refined[i - 1].score);
      }
    }
  }
}

// refineMatches: verification drops a match that finds no edges (min_fit 0.5) and keeps it
// unrefined with min_fit 0; duplicates go before refinement; matches without a shape pass.
TEST_F(PinRefine, RefineMatchesVerifies) {
  const dtt::Similarity2D truth{240.0, 180.0, -40.0, 1.0};
  const int tid = nearestTemplate(*model_, truth);
  const dtt::Template& t = model_->templates[tid];
  const dtt::Match hand = matchOf(*model_, tid, static_cast<int>(std::lround(truth.x - t.anchor.x)),
                                  static_cast<int>(std::lround(truth.y - t.anchor.y)));
  ASSERT_TRUE(hand.placed);
  const cv::Mat blank(kFrame, CV_8UC3, cv::Scalar(140, 150, 155));
  dtt::RefineOptions ro;
  ro.mode = dtt::RefineMode::Full;
  ASSERT_EQ(ro.min_fit, 0.5f) << "the documented default";
  EXPECT_TRUE(dtt::refineMatches(blank, *model_, {hand}, ro).empty()) << "min_fit 0.5 drops a match with no edges";
  ro.min_fit = 0;
  std::vector<dtt::Match> kept = dtt::refineMatches(blank, *model_, {hand}, ro);
  ASSERT_EQ(kept.size(), 1u) << "min_fit 0 keeps every match";
  expectSameMatch(kept[0], hand);  // unrefined: as it came
  // Duplicates (same part, rotated-box IoU above 0.5) are dropped before refinement; the better stays.
  dtt::Match twin = hand;
  twin.score = hand.score - 5;
  twin.x += 1;
  dtt::placeMatch(*model_, twin);
  kept = dtt::refineMatches(blank, *model_, {twin, hand}, ro);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].score, hand.score);
  ro.duplicate_iou = 1.0f;  // off
  EXPECT_EQ(dtt::refineMatches(blank, *model_, {twin, hand}, ro).size(), 2u);
  ro.duplicate_iou = 0.5f;
  // A match whose template has no shape passes unchanged, even under min_fit.
  dtt::Model shapeless = *model_;
  shapeless.templates[tid].shape_id = -1;
  dtt::Match plain = hand;
  dtt::placeMatch(shapeless, plain);
  ro.min_fit = 0.5f;
  kept = dtt::refineMatches(blank, shapeless, {plain}, ro);
  ASSERT_EQ(kept.size(), 1u);
  expectSameMatch(kept[0], plain);
  // Mode none: the input as it is, duplicates included.
  ro.mode = dtt::RefineMode::None;
  EXPECT_EQ(dtt::refineMatches(blank, *model_, {hand, hand}, ro).size(), 2u);

  // On the part: grey, BGR and BGRA frames give the same refinement.
  ro.mode = dtt::RefineMode::Full;
  const cv::Mat bgr = dtt::eval::warpPart(image_, shape().origin, truth, kFrame);
  cv::Mat bgra;
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  const std::vector<dtt::Match> g = dtt::refineMatches(gray(bgr), *model_, {hand}, ro);
  const std::vector<dtt::Match> c3 = dtt::refineMatches(bgr, *model_, {hand}, ro);
  const std::vector<dtt::Match> c4 = dtt::refineMatches(bgra, *model_, {hand}, ro);
  ASSERT_EQ(g.size(), 1u);
  ASSERT_EQ(c3.size(), 1u);
  ASSERT_EQ(c4.size(), 1u);
  EXPECT_TRUE(g[0].refined);
  EXPECT_LT(errorOf(g[0].placement, truth, shape()).centre_px, 0.1);
  expectSameMatch(c3[0], g[0]);
  expectSameMatch(c4[0], g[0]);
}

TEST(RefineMode, NamesRoundTrip) {
  for (dtt::RefineMode m : {dtt::RefineMode::None, dtt::RefineMode::Fast, dtt::RefineMode::Full}) {
    dtt::RefineMode back = dtt::RefineMode::None;
    ASSERT_TRUE(dtt::parseRefineMode(dtt::refineModeName(m), back)) << dtt::refineModeName(m);
    EXPECT_EQ(back, m);
  }
  EXPECT_EQ(static_cast<int>(dtt::RefineMode::None), 0);
  EXPECT_EQ(static_cast<int>(dtt::RefineMode::Fast), 1);
  EXPECT_EQ(static_cast<int>(dtt::RefineMode::Full), 2);
  dtt::RefineMode m = dtt::RefineMode::Fast;
  for (const char* junk : {"", "Full", "fast ", "ful", "1", "none,fast"}) EXPECT_FALSE(dtt::parseRefineMode(junk, m)) << junk;
  const dtt::RefineOptions o;
  EXPECT_EQ(o.mode, dtt::RefineMode::None);
}

}  // namespace
