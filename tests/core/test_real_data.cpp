// Real pictures from ../shared/data/sbm (or $DTT_DATA/sbm). These tests FAIL when the data is missing.
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/train.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>

namespace fs = std::filesystem;

namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Reads an image or fails the test, saying where it looked and how to point at the data.
cv::Mat mustRead(const std::string& path, int flags = cv::IMREAD_COLOR) {
  cv::Mat img = cv::imread(path, flags);
  if (img.empty())
    ADD_FAILURE() << "cannot read " << path << ": the real data is missing (set DTT_DATA to the folder holding sbm/)";
  return img;
}

// Independent estimate of the part's rotation in test.png: normalized cross-correlation of the
// training crop's centre (a disc inside the box, so rotating it adds no padding) rotated over
// -90..90 deg, at half resolution. Positive = counter-clockwise, as cv::getRotationMatrix2D.
float nccRotation(const cv::Mat& train, const cv::Rect& box, const cv::Mat& test) {
  cv::Mat tg, sg;
  cv::cvtColor(train(box), tg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(test, sg, cv::COLOR_BGR2GRAY);
  cv::resize(tg, tg, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::resize(sg, sg, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  const cv::Point2f c(tg.cols * 0.5f, tg.rows * 0.5f);
  const int side = static_cast<int>(std::min(tg.cols, tg.rows) / std::sqrt(2.0)) - 2;
  const cv::Rect inner(static_cast<int>(c.x) - side / 2, static_cast<int>(c.y) - side / 2, side, side);
  auto score = [&](float deg) {
    cv::Mat rot, r;
    cv::warpAffine(tg, rot, cv::getRotationMatrix2D(c, deg, 1.0), tg.size(), cv::INTER_LINEAR);
    cv::matchTemplate(sg, rot(inner), r, cv::TM_CCOEFF_NORMED);
    double mx = 0;
    cv::minMaxLoc(r, nullptr, &mx);
    return mx;
  };
  float best = 0;
  double best_score = -2;
  for (float a = -90; a < 90; a += 2)
    if (const double v = score(a); v > best_score) { best_score = v; best = a; }
  const float coarse = best;
  for (float a = coarse - 2; a <= coarse + 2; a += 0.5f)
    if (const double v = score(a); v > best_score) { best_score = v; best = a; }
  std::printf("case1: NCC says the part is rotated %.1f deg (correlation %.2f)\n", best, best_score);
  return best;
}

// case1: the machined part in train.png at about x 130..400, y 110..380, rotated in test.png.
// The engine rotates training views with cv::getRotationMatrix2D, so a positive template rotation
// is counter-clockwise on screen. The inner part (disc, tube, caps) is symmetric under a half turn,
// so rotations are compared modulo 180 deg.
TEST(RealData, Case1PartIsFoundAtItsRotation) {
  const std::string dir = dtt::test::dataDir() + "/sbm/case1";
  const cv::Mat train = mustRead(dir + "/train.png"), test = mustRead(dir + "/test.png");
  ASSERT_FALSE(train.empty());
  ASSERT_FALSE(test.empty());
  auto model = std::make_shared<dtt::Model>();
  const int obj = model->addObject("part", dir + "/train.png");
  const cv::Rect box(cv::Point(130, 110), cv::Point(400, 380));
  cv::Mat mask = cv::Mat::zeros(train.size(), CV_8U);
  mask(box).setTo(255);
  dtt::TrainOptions opt;
  opt.rotations = {-180, 175, 5};
  auto t0 = std::chrono::steady_clock::now();
  const auto st = dtt::trainFromImage(*model, obj, train, mask, opt);
  std::printf("case1: %d views, %d templates kept, trained in %.0f ms\n", st.generated, st.kept, msSince(t0));
  ASSERT_GT(st.kept, 30);

  dtt::Matcher matcher(model);
  dtt::MatchOptions mo;
  mo.threshold = 80;
  t0 = std::chrono::steady_clock::now();
  const auto ms = dtt::nms(matcher.detect(test, mo), {0.3f, dtt::NmsMode::PerObject});
  std::printf("case1: matched in %.0f ms, %zu detections after NMS\n", msSince(t0), ms.size());
  ASSERT_FALSE(ms.empty()) << "the part was not found in " << dir << "/test.png";
  const auto& best = ms[0];
  const float rot = model->templates[best.template_id].rotation;
  std::printf("case1: best score %.1f, rotation %.1f deg (negative = clockwise on screen), box x %d..%d y %d..%d\n",
              best.score, rot, best.box.x, best.box.br().x, best.box.y, best.box.br().y);
  EXPECT_GE(best.score, 85.0f);
  const float truth = nccRotation(train, box, test);
  // Well away from 0 (the part is visibly turned), and within one training step of the truth.
  const float off = std::fmod(std::fabs(rot - truth), 180.0f);
  EXPECT_LE(std::min(off, 180.0f - off), 5.0f) << "engine " << rot << " deg vs NCC " << truth << " deg";
  EXPECT_GE(std::fabs(std::remainder(rot, 180.0f)), 15.0f) << "found unrotated";
  // The part turns in place: its box centre stays near the training box centre (265, 245).
  const cv::Point2f c(best.box.x + best.box.width * 0.5f, best.box.y + best.box.height * 0.5f);
  std::printf("case1: found at box centre %.0f,%.0f\n", c.x, c.y);
  EXPECT_LT(cv::norm(c - cv::Point2f(265, 245)), 40.0);
}

// case5: the pin learnt from its RGBA template (alpha = mask), looked for in 31 real frames.
class Case5 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string dir = dtt::test::dataDir() + "/sbm/case5";
    rgba_ = cv::imread(dir + "/train.png", cv::IMREAD_UNCHANGED);
    if (fs::is_directory(dir + "/test"))
      for (const auto& e : fs::directory_iterator(dir + "/test"))
        if (e.path().extension() == ".png") frames_.push_back(e.path().string());
    std::sort(frames_.begin(), frames_.end());
    if (rgba_.empty() || rgba_.channels() != 4) return;
    cv::Mat alpha;
    cv::extractChannel(rgba_, alpha, 3);
    // This file's alpha is opaque everywhere, so it says nothing about the pin: segment it.
    double amin = 0, amax = 0;
    cv::minMaxLoc(alpha, &amin, &amax);
    if (amin == amax) alpha = dtt::autoMask(rgba_);
    model_ = std::make_shared<dtt::Model>();
    const int obj = model_->addObject("pin", dir + "/train.png");
    dtt::TrainOptions opt;
    opt.rotations = {-180, 170, 10};
    opt.scales = {0.8f, 1.2f, 0.1f};
    const auto t0 = std::chrono::steady_clock::now();
    const auto st = dtt::trainFromImage(*model_, obj, rgba_, alpha, opt);
    std::printf("case5: %d views, %d templates kept, trained in %.0f ms\n", st.generated, st.kept, msSince(t0));
  }
  static void TearDownTestSuite() { model_.reset(); }

  void SetUp() override {
    const std::string dir = dtt::test::dataDir() + "/sbm/case5";
    ASSERT_FALSE(rgba_.empty()) << "cannot read " << dir << "/train.png: the real data is missing (set DTT_DATA)";
    ASSERT_EQ(rgba_.channels(), 4) << dir << "/train.png has no alpha channel";
    ASSERT_EQ(frames_.size(), 31u) << "expected the 31 test frames in " << dir << "/test";
    ASSERT_TRUE(model_);
    ASSERT_GT(model_->templates.size(), 30u);
  }

  static cv::Mat rgba_;
  static std::vector<std::string> frames_;
  static std::shared_ptr<dtt::Model> model_;
};
cv::Mat Case5::rgba_;
std::vector<std::string> Case5::frames_;
std::shared_ptr<dtt::Model> Case5::model_;

// At the engine's default threshold (80%). Every frame shows at least one pin lying flat and
// fully visible, as in the template; "most frames" is taken as at least three quarters (24 of 31),
// leaving room for frames where the visible pins are tilted, piled or blurred.
TEST_F(Case5, PinIsFoundInMostFrames) {
  dtt::Matcher matcher(model_);
  dtt::MatchOptions mo;
  mo.threshold = 80;
  int found = 0;
  double total_ms = 0;
  for (const auto& f : frames_) {
    const cv::Mat img = mustRead(f);
    ASSERT_FALSE(img.empty());
    const auto t0 = std::chrono::steady_clock::now();
    const auto ms = dtt::nms(matcher.detect(img, mo), {0.3f, dtt::NmsMode::PerObject});
    total_ms += msSince(t0);
    found += !ms.empty();
    if (!ms.empty())
      std::printf("case5: %s: %zu detections, best %.1f at %d,%d rotation %.0f\n", fs::path(f).filename().c_str(),
                  ms.size(), ms[0].score, ms[0].box.x, ms[0].box.y, model_->templates[ms[0].template_id].rotation);
    else
      std::printf("case5: %s: no detection\n", fs::path(f).filename().c_str());
  }
  std::printf("case5: pin found in %d of %zu frames at threshold 80 (%.0f ms per frame)\n", found, frames_.size(),
              total_ms / frames_.size());
  EXPECT_GE(found, 24);
}

// With the coarse gate held fixed, the threshold acts on the final (level 0) score: raising it
// only drops detections whose final score is below it. Every detection (after NMS) that scores
// >= 80 when searched at 60 must come back, at the same place, when searched at 80. (Single
// positions may move: the finest grid's gate follows the threshold, so a pixel reached only
// from a grid position far below 80 is not refined; a neighbour of it is.)
TEST_F(Case5, ThresholdActsOnTheFinalScoreOnly) {
  dtt::Matcher matcher(model_);
  int lost = 0, checked = 0;
  for (const auto& f : frames_) {
    const cv::Mat img = mustRead(f);
    ASSERT_FALSE(img.empty());
    auto pyr = dtt::buildPyramid(img, model_->params);
    dtt::MatchOptions lo, hi;
    lo.threshold = 60;
    hi.threshold = 80;
    lo.coarse_threshold = hi.coarse_threshold = 80;
    const auto low = dtt::nms(matcher.match(*pyr, lo), {0.3f, dtt::NmsMode::PerObject});
    const auto high = matcher.match(*pyr, hi);
    for (const auto& m : low) {
      if (m.score < 80) continue;
      ++checked;
      bool kept = false;
      for (const auto& h : high) kept |= dtt::iou(h.box, m.box) >= 0.7f;
      if (!kept) {
        if (++lost <= 5)
          ADD_FAILURE() << fs::path(f).filename().string() << ": template " << m.template_id << " scores " << m.score
                        << " at " << m.x << "," << m.y << " with threshold 60, but is missing with threshold 80";
      }
    }
  }
  std::printf("case5: %d of %d detections scoring >= 80 are lost when the threshold is 80 instead of 60\n", lost,
              checked);
  EXPECT_GT(checked, 20);
  EXPECT_EQ(lost, 0);
}

}  // namespace
