// Test images with exact ground truth (dtt-eval's dtt/composites.hpp): similarity warps of a
// picture, noise, the empty table under real frames, and piles of parts. The pile and warp tests
// use the bundled pin picture; the empty-table test the real frames of ../shared/data/sbm/case5
// (or $DTT_DATA/sbm/case5). Both FAIL when their data is missing.
#include "dtt/composites.hpp"
#include "dtt/nms.hpp"
#include "dtt/shape.hpp"
#include "dtt/train.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kPin = std::string(DTT_SOURCE_ROOT) + "/examples/data/pin/train.png";

// The 2x3 affine of a similarity about `origin` (as composites.cpp documents it: origin + p of
// the source lands at s.apply(p)), built independently here from Similarity2D::apply.
cv::Mat affineOf(const dtt::Similarity2D& s, cv::Point2f origin) {
  const cv::Point2d t = s.apply({0, 0}), ex = s.apply({1, 0}) - t, ey = s.apply({0, 1}) - t;
  cv::Mat M = (cv::Mat_<double>(2, 3) << ex.x, ey.x, 0, ex.y, ey.y, 0);
  M.at<double>(0, 2) = t.x - (ex.x * origin.x + ey.x * origin.y);
  M.at<double>(1, 2) = t.y - (ex.y * origin.x + ey.y * origin.y);
  return M;
}

// Intensity-weighted centre of the bright blob around the maximum of a grey image (black background).
cv::Point2d blobCentre(const cv::Mat& bgr, int radius) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  cv::Point mx;
  cv::minMaxLoc(g, nullptr, nullptr, nullptr, &mx);
  double sw = 0, sx = 0, sy = 0;
  for (int y = std::max(0, mx.y - radius); y <= std::min(g.rows - 1, mx.y + radius); ++y)
    for (int x = std::max(0, mx.x - radius); x <= std::min(g.cols - 1, mx.x + radius); ++x) {
      const double w = g.at<uint8_t>(y, x);
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  return {sx / sw, sy / sw};
}

// Similarity2D's sense: counter-clockwise on screen (y down), as cv::getRotationMatrix2D.
TEST(Similarity2D, TurnsCounterClockwiseOnScreen) {
  const dtt::Similarity2D s{10, 20, 90, 2};
  const cv::Point2d p = s.apply({1, 0});
  EXPECT_NEAR(p.x, 10, 1e-12);
  EXPECT_NEAR(p.y, 18, 1e-12) << "+x turns up the screen";
  const cv::Vec2d n = s.turn({0, 1});
  EXPECT_NEAR(n[0], 1, 1e-12);
  EXPECT_NEAR(n[1], 0, 1e-12);
  // The same as cv::getRotationMatrix2D about the origin.
  const cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(0, 0), 33.3, 1.7);
  const dtt::Similarity2D t{0, 0, 33.3, 1.7};
  const cv::Point2d q = t.apply({4, -7});
  EXPECT_NEAR(q.x, R.at<double>(0, 0) * 4 + R.at<double>(0, 1) * -7, 1e-9);
  EXPECT_NEAR(q.y, R.at<double>(1, 0) * 4 + R.at<double>(1, 1) * -7, 1e-9);
}

// A single bright pixel at an integer place, warped so that it lands on an integer place again
// (quarter turns, integer scales and shifts): bicubic then samples it exactly, so the frame is
// that one pixel at truth.apply(p) and nothing else.
TEST(WarpPart, APixelLandsExactlyWhereTheTruthSays) {
  cv::Mat img = cv::Mat::zeros(150, 200, CV_8UC3);
  const cv::Point dot(130, 60);
  img.at<cv::Vec3b>(dot) = cv::Vec3b(255, 255, 255);
  const cv::Point2f origin(100, 75);
  const cv::Point2d p(dot.x - origin.x, dot.y - origin.y);
  for (const dtt::Similarity2D& truth : {dtt::Similarity2D{250, 120, 0, 1}, dtt::Similarity2D{250, 120, 90, 1},
                                         dtt::Similarity2D{250, 120, -90, 1}, dtt::Similarity2D{250, 120, 180, 1},
                                         dtt::Similarity2D{201, 157, 90, 2}}) {
    SCOPED_TRACE("angle " + std::to_string(truth.angle) + " scale " + std::to_string(truth.scale));
    const cv::Mat out = dtt::eval::warpPart(img, origin, truth, cv::Size(400, 300));
    ASSERT_EQ(out.size(), cv::Size(400, 300));
    ASSERT_EQ(out.type(), CV_8UC3);
    const cv::Point2d q = truth.apply(p);
    const cv::Point at(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
    ASSERT_NEAR(q.x, at.x, 1e-9);
    ASSERT_NEAR(q.y, at.y, 1e-9);
    EXPECT_EQ(out.at<cv::Vec3b>(at), cv::Vec3b(255, 255, 255));
    cv::Mat g;
    cv::cvtColor(out, g, cv::COLOR_BGR2GRAY);
    cv::Point mx;
    double peak = 0;
    cv::minMaxLoc(g, nullptr, &peak, nullptr, &mx);
    EXPECT_EQ(mx, at);
    if (truth.scale == 1) {
      EXPECT_EQ(cv::countNonZero(g), 1) << "a quarter turn moves pixels, it blurs nothing";
    }
  }
}

// A smooth blob anywhere: its centre lands at truth.apply(p) to a few hundredths of a pixel, at
// angles, scales and sub-pixel shifts off every grid; and warpPart is getRotationMatrix2D's warp
// when the truth keeps the origin in place.
TEST(WarpPart, ABlobsCentreFollowsTheTruth) {
  cv::Mat f(150, 200, CV_32F);
  const cv::Point2d centre(131.0, 58.0);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x)
      f.at<float>(y, x) = static_cast<float>(250 * std::exp(-(std::pow(x - centre.x, 2) + std::pow(y - centre.y, 2)) / (2 * 2.5 * 2.5)));
  cv::Mat g8, img;
  f.convertTo(g8, CV_8U);
  cv::cvtColor(g8, img, cv::COLOR_GRAY2BGR);
  const cv::Point2f origin(97.5f, 71.25f);
  const cv::Point2d p = centre - cv::Point2d(origin);
  double worst = 0;
  for (const dtt::Similarity2D& truth : {dtt::Similarity2D{200.37, 151.81, 37.3, 0.93}, dtt::Similarity2D{180.62, 140.15, -121.8, 1.17},
                                         dtt::Similarity2D{210.09, 133.44, 177.6, 0.86}, dtt::Similarity2D{190.5, 160.25, 271.0, 1.0}}) {
    const cv::Mat out = dtt::eval::warpPart(img, origin, truth, cv::Size(400, 300));
    const cv::Point2d got = blobCentre(out, 9), want = truth.apply(p);
    const double err = std::hypot(got.x - want.x, got.y - want.y);
    worst = std::max(worst, err);
    EXPECT_LT(err, 0.05) << "angle " << truth.angle << ": blob at (" << got.x << ", " << got.y << "), truth says ("
                         << want.x << ", " << want.y << ")";
  }
  std::printf("blob centre: worst %.4f px from truth.apply(p)\n", worst);
  // Origin kept: the same warp as cv::getRotationMatrix2D about it.
  const dtt::Similarity2D keep{origin.x, origin.y, 23.0, 1.1};
  cv::Mat theirs;
  cv::warpAffine(img, theirs, cv::getRotationMatrix2D(origin, 23.0, 1.1), img.size(), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
  cv::Mat diff;
  cv::absdiff(dtt::eval::warpPart(img, origin, keep, img.size()), theirs, diff);
  double most = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &most);
  EXPECT_LE(most, 1.0);
  // And our own affine built from Similarity2D::apply.
  cv::Mat ours;
  const dtt::Similarity2D moved{210.09, 133.44, 177.6, 0.86};
  cv::warpAffine(img, ours, affineOf(moved, origin), cv::Size(400, 300), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
  cv::absdiff(dtt::eval::warpPart(img, origin, moved, cv::Size(400, 300)), ours, diff);
  cv::minMaxLoc(diff.reshape(1), nullptr, &most);
  EXPECT_LE(most, 1.0);
}

// On the real pin: the shape learnt from the warp (under the training mask warped alike) has its
// box where the truth puts the training shape's box.
TEST(WarpPart, ThePinsBoxLandsAtTheTruth) {
  const cv::Mat image = cv::imread(kPin, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << "cannot read " << kPin;
  const cv::Mat mask = dtt::autoMask(image);
  const cv::Rect bb = cv::boundingRect(mask);
  const cv::Point2f origin(bb.x + bb.width * 0.5f, bb.y + bb.height * 0.5f);
  const dtt::ObjectShape shape = dtt::makeObjectShape(image, mask, origin);
  for (const dtt::Similarity2D& truth : {dtt::Similarity2D{240.4, 180.7, 31.0, 1.0}, dtt::Similarity2D{230.2, 170.9, -100.0, 1.15},
                                         dtt::Similarity2D{250.6, 175.2, 163.0, 0.85}}) {
    SCOPED_TRACE("angle " + std::to_string(truth.angle));
    const cv::Size size(480, 360);
    const cv::Mat frame = dtt::eval::warpPart(image, origin, truth, size);
    const cv::Mat fmask = dtt::eval::warpPart(mask, origin, truth, size) > 127;
    const dtt::ObjectShape seen = dtt::makeObjectShape(frame, fmask, cv::Point2f(0, 0));
    const cv::Point2d want = truth.apply(cv::Point2d(shape.rbox.center));
    const double area_ratio = seen.rbox.size.area() / (shape.rbox.size.area() * truth.scale * truth.scale);
    const cv::RotatedRect placed = dtt::placeBox(shape, truth);
    std::printf("pin warp at %.0f deg: box centre %.3f px from the truth, area ratio %.4f, rotated IoU %.4f\n", truth.angle,
                std::hypot(seen.rbox.center.x - want.x, seen.rbox.center.y - want.y), area_ratio,
                dtt::rotatedIou(placed, seen.rbox));
    EXPECT_NEAR(seen.rbox.center.x, want.x, 0.5);
    EXPECT_NEAR(seen.rbox.center.y, want.y, 0.5);
    EXPECT_NEAR(area_ratio, 1.0, 0.03);
    EXPECT_GT(dtt::rotatedIou(placed, seen.rbox), 0.95f) << "the box turns with the part";
    // The training shape's edge points, mapped by the truth, lie on the frame's edges: searched
    // along their turned normals (as refinement searches), nearly all are found within 1.5 px and
    // their median offset is a small fraction of a pixel.
    cv::Mat grey, gx, gy;
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    dtt::edgeGradients(grey, truth.scale, gx, gy);
    std::vector<float> off;
    double signed_sum = 0;
    for (const dtt::EdgePoint& e : shape.edges) {
      const cv::Point2d q = truth.apply(cv::Point2d(e.x, e.y));
      const cv::Vec2d n = truth.turn(cv::Vec2d(e.nx, e.ny));
      const float t = dtt::findEdgeAlong(gx, gy, cv::Point2f(static_cast<float>(q.x), static_cast<float>(q.y)),
                                         cv::Vec2f(static_cast<float>(n[0]), static_cast<float>(n[1])), 1.5f, 12.0f, true);
      if (std::isfinite(t)) {
        off.push_back(std::fabs(t));
        signed_sum += t;
      }
    }
    ASSERT_FALSE(off.empty());
    std::nth_element(off.begin(), off.begin() + off.size() / 2, off.end());
    const double found = static_cast<double>(off.size()) / shape.edges.size();
    const double mean_signed = signed_sum / off.size();
    std::printf("  %zu edge points: %.1f %% found, median |offset| %.3f px, mean offset %+.3f px\n", shape.edges.size(),
                100 * found, off[off.size() / 2], mean_signed);
    EXPECT_GT(found, 0.9);
    EXPECT_LT(off[off.size() / 2], 0.3f);
    // Measured +0.011 (scale 1), -0.029 (1.15), +0.059 px (0.85): the edges of a shrunken part sit
    // slightly off (the blur scales with the part, the 3x3 Sobel and the bicubic warp do not).
    EXPECT_LT(std::fabs(mean_signed), 0.1) << "little bias along the normals";
  }
}

TEST(AddNoise, HasItsSigmaAndIsDeterministic) {
  const cv::Mat grey(240, 320, CV_8UC3, cv::Scalar(120, 128, 136));
  EXPECT_EQ(cv::norm(dtt::eval::addNoise(grey, 0, 1), grey, cv::NORM_INF), 0.0) << "sigma 0 = the image";
  const cv::Mat a = dtt::eval::addNoise(grey, 5, 7), b = dtt::eval::addNoise(grey, 5, 7), c = dtt::eval::addNoise(grey, 5, 8);
  ASSERT_EQ(a.size(), grey.size());
  ASSERT_EQ(a.type(), grey.type());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << "same seed, same noise";
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0) << "another seed, other noise";
  cv::Mat d;
  a.convertTo(d, CV_32F);
  cv::Mat g;
  grey.convertTo(g, CV_32F);
  d -= g;
  cv::Scalar mean, sd;
  cv::meanStdDev(d.reshape(1), mean, sd);
  EXPECT_NEAR(mean[0], 0, 0.2);
  EXPECT_NEAR(sd[0], 5, 0.25);
  // Saturates instead of wrapping round.
  const cv::Mat white(64, 64, CV_8U, cv::Scalar(255));
  const cv::Mat n = dtt::eval::addNoise(white, 20, 3);
  double lo = 0;
  cv::minMaxLoc(n, &lo);
  EXPECT_GT(lo, 100);
}

// ---- piles ----

class Piles : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    image_ = cv::imread(kPin, cv::IMREAD_COLOR);
    if (image_.empty()) return;
    mask_ = dtt::autoMask(image_);
    const cv::Rect bb = cv::boundingRect(mask_);
    shape_ = dtt::makeObjectShape(image_, mask_, cv::Point2f(bb.x + bb.width * 0.5f, bb.y + bb.height * 0.5f));
  }
  void SetUp() override { ASSERT_FALSE(image_.empty()) << "cannot read " << kPin; }

  static cv::Mat image_, mask_;
  static dtt::ObjectShape shape_;
};

cv::Mat Piles::image_, Piles::mask_;
dtt::ObjectShape Piles::shape_;

const cv::Mat& table() {
  static const cv::Mat t(480, 640, CV_8UC3, cv::Scalar(150, 160, 168));
  return t;
}

TEST_F(Piles, PartsLieInsideAndStayVisible) {
  for (uint64_t seed : {1u, 2u, 3u, 4u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    dtt::eval::PileOptions o;
    o.seed = seed;
    const dtt::eval::Pile pile = dtt::eval::makePile(image_, mask_, shape_, table(), o);
    ASSERT_EQ(pile.image.size(), table().size());
    ASSERT_EQ(pile.image.type(), CV_8UC3);
    ASSERT_GE(pile.parts.size(), 3u);
    ASSERT_LE(pile.parts.size(), static_cast<size_t>(o.parts));
    // Visibility recomputed here: each part's mask at its placement, later parts on top.
    const cv::Size size = table().size();
    cv::Mat owner(size, CV_32S, cv::Scalar(-1));
    std::vector<double> area;
    for (size_t i = 0; i < pile.parts.size(); ++i) {
      const dtt::eval::PilePart& part = pile.parts[i];
      cv::Mat w;
      cv::warpAffine(mask_ > 0, w, affineOf(part.placement, shape_.origin), size, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
      w = w > 127;
      area.push_back(cv::countNonZero(w));
      owner.setTo(static_cast<int>(i), w);
      // Inside the frame, outline and box.
      for (const cv::Point2f& q : dtt::placeOutline(shape_, part.placement)) {
        EXPECT_GE(q.x, 0);
        EXPECT_GE(q.y, 0);
        EXPECT_LE(q.x, size.width - 1);
        EXPECT_LE(q.y, size.height - 1);
      }
      cv::Point2f corners[4];
      part.rbox.points(corners);
      for (const cv::Point2f& q : corners) EXPECT_TRUE(cv::Rect2f(0, 0, size.width, size.height).contains(q)) << i;
      const cv::RotatedRect rb = dtt::placeBox(shape_, part.placement);
      EXPECT_EQ(part.rbox.center, rb.center);
      EXPECT_EQ(part.rbox.size, rb.size);
      EXPECT_EQ(part.rbox.angle, rb.angle);
      EXPECT_GE(part.placement.scale, o.min_scale);
      EXPECT_LE(part.placement.scale, o.max_scale);
    }
    double least = 1;
    for (size_t i = 0; i < pile.parts.size(); ++i) {
      const float v = pile.parts[i].visible;
      least = std::min<double>(least, v);
      EXPECT_GE(v, 1 - o.max_occlusion - 1e-4f) << "part " << i;
      EXPECT_LE(v, 1.0f) << "part " << i;
      cv::Mat mine = owner == static_cast<int>(i);
      const double seen = cv::countNonZero(mine) / area[i];
      EXPECT_NEAR(v, seen, 1e-3) << "part " << i << ": reported " << v << ", recomputed " << seen;
      // What shows of the part is the dark pin, not the table.
      cv::Mat grey;
      cv::cvtColor(pile.image, grey, cv::COLOR_BGR2GRAY);
      EXPECT_LT(cv::mean(grey, mine)[0], 120) << "part " << i;
    }
    std::printf("pile seed %d: %zu parts, least visible %.3f\n", static_cast<int>(seed), pile.parts.size(), least);
  }
}

TEST_F(Piles, AreDeterministicForASeed) {
  dtt::eval::PileOptions o;
  o.seed = 11;
  const dtt::eval::Pile a = dtt::eval::makePile(image_, mask_, shape_, table(), o);
  const dtt::eval::Pile b = dtt::eval::makePile(image_, mask_, shape_, table(), o);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  ASSERT_EQ(a.parts.size(), b.parts.size());
  for (size_t i = 0; i < a.parts.size(); ++i) {
    EXPECT_EQ(a.parts[i].placement.x, b.parts[i].placement.x);
    EXPECT_EQ(a.parts[i].placement.y, b.parts[i].placement.y);
    EXPECT_EQ(a.parts[i].placement.angle, b.parts[i].placement.angle);
    EXPECT_EQ(a.parts[i].placement.scale, b.parts[i].placement.scale);
    EXPECT_EQ(a.parts[i].visible, b.parts[i].visible);
  }
  o.seed = 12;
  const dtt::eval::Pile c = dtt::eval::makePile(image_, mask_, shape_, table(), o);
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_INF), 0.0);
  ASSERT_FALSE(c.parts.empty());
  EXPECT_NE(a.parts[0].placement.x, c.parts[0].placement.x);
}

TEST_F(Piles, OptionsAreHonoured) {
  dtt::eval::PileOptions o;
  o.seed = 5;
  o.max_occlusion = 0;  // no part covers another at all
  o.parts = 6;
  const dtt::eval::Pile apart = dtt::eval::makePile(image_, mask_, shape_, table(), o);
  ASSERT_FALSE(apart.parts.empty());
  EXPECT_LE(apart.parts.size(), 6u);
  for (const dtt::eval::PilePart& p : apart.parts) EXPECT_EQ(p.visible, 1.0f);
  o.parts = 1;
  EXPECT_EQ(dtt::eval::makePile(image_, mask_, shape_, table(), o).parts.size(), 1u);
  // No blur, no noise, gain 1, one part: away from the part the table is only the left-right
  // lighting ramp (+-10 %, always applied): every column one colour, within 10 % of the table.
  o.blur_sigma = 0;
  o.noise_sigma = 0;
  o.light_min = o.light_max = 1;
  const dtt::eval::Pile one = dtt::eval::makePile(image_, mask_, shape_, table(), o);
  ASSERT_EQ(one.parts.size(), 1u);
  cv::Mat far(table().size(), CV_8U, cv::Scalar(255));
  cv::Point2f corners[4];
  one.parts[0].rbox.points(corners);
  std::vector<cv::Point> poly;
  for (const cv::Point2f& q : corners) poly.emplace_back(cvRound(q.x), cvRound(q.y));
  cv::fillConvexPoly(far, poly, cv::Scalar(0));
  cv::erode(far, far, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(9, 9)));
  cv::Mat grey, table_grey;
  cv::cvtColor(one.image, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(table(), table_grey, cv::COLOR_BGR2GRAY);
  const double t0 = table_grey.at<uint8_t>(0, 0);
  for (int x = 0; x < grey.cols; x += 7) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(grey.col(x), &lo, &hi, nullptr, nullptr, far.col(x));
    EXPECT_LE(hi - lo, 1.0) << "column " << x;
    EXPECT_NEAR(lo, t0, 0.1 * t0 + 1) << "column " << x;
  }
  // Bad inputs.
  EXPECT_THROW(dtt::eval::makePile(cv::Mat(), mask_, shape_, table(), o), std::invalid_argument);
  EXPECT_THROW(dtt::eval::makePile(image_, mask_(cv::Rect(0, 0, 10, 10)), shape_, table(), o), std::invalid_argument);
  cv::Mat grey_table;
  cv::cvtColor(table(), grey_table, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(dtt::eval::makePile(image_, mask_, shape_, grey_table, o), std::invalid_argument);
}

// ---- the empty table under real frames ----

TEST(EmptyBackground, RemovesThePartsFromTheRealFrames) {
  const std::string dir = dtt::test::dataDir() + "/sbm/case5/test";
  std::vector<std::string> names;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".png") names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  ASSERT_EQ(names.size(), 31u) << "expected the 31 frames of " << dir
                               << ": the real data is missing (set DTT_DATA to the folder holding sbm/)";
  std::vector<cv::Mat> frames;
  double dark_in_frames = 0;
  for (const std::string& n : names) {
    frames.push_back(cv::imread(n, cv::IMREAD_COLOR));
    ASSERT_FALSE(frames.back().empty()) << n;
    cv::Mat g;
    cv::cvtColor(frames.back(), g, cv::COLOR_BGR2GRAY);
    dark_in_frames += cv::countNonZero(g < 90) / static_cast<double>(g.total());
  }
  dark_in_frames /= frames.size();
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat bg = dtt::eval::emptyBackground(frames);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(bg.size(), cv::Size(640, 480));
  ASSERT_EQ(bg.type(), CV_8UC3);
  cv::Mat g;
  cv::cvtColor(bg, g, cv::COLOR_BGR2GRAY);
  const double dark = cv::countNonZero(g < 90) / static_cast<double>(g.total());
  std::printf("emptyBackground: %.2f %% of pixels below grey 90 (the frames: %.2f %% on average), %.1f s\n", 100 * dark,
              100 * dark_in_frames, secs);
  EXPECT_GT(dark_in_frames, 0.02) << "the frames show dark parts (else this test proves nothing)";
  EXPECT_LT(dark, 0.005);
  // The table it shows is the frames' table: where frame 0 shows no part they agree, up to the
  // frame's exposure (the frames' means range over 164..203 grey).
  cv::Mat f0;
  cv::cvtColor(frames[0], f0, cv::COLOR_BGR2GRAY);
  cv::Mat local;
  cv::GaussianBlur(f0, local, cv::Size(), 15);
  cv::Mat table0 = f0 >= local * 0.9;
  cv::erode(table0, table0, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
  cv::Mat bgf, f0f;
  g.convertTo(bgf, CV_32F);
  f0.convertTo(f0f, CV_32F);
  const double gain = cv::mean(bgf, table0)[0] / cv::mean(f0f, table0)[0];
  cv::Mat diff = cv::abs(bgf - f0f * gain);
  const double agree = cv::mean(diff, table0)[0];
  std::printf("emptyBackground vs frame 0's table: gain %.3f, mean difference %.2f grey levels\n", gain, agree);
  EXPECT_LT(agree, 6.0);
  // Bad inputs.
  EXPECT_THROW(dtt::eval::emptyBackground({}), std::invalid_argument);
  cv::Mat small;
  cv::resize(frames[1], small, cv::Size(320, 240));
  EXPECT_THROW(dtt::eval::emptyBackground({frames[0], small}), std::invalid_argument);
  EXPECT_THROW(dtt::eval::emptyBackground({f0}), std::invalid_argument) << "grey frames";
}

}  // namespace
