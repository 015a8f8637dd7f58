// Online learning (dtt/online.hpp) and regions files (dtt/regions.hpp): a turntable of the
// arrow on clutter, the min-difference rule, the model it builds, and the regions reader.
#include "dtt/matcher.hpp"
#include "dtt/online.hpp"
#include "dtt/regions.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>

namespace {

constexpr float kArrow = 80;

// Frame `i` of a clip: the arrow turning 4 degrees a frame while it drifts across clutter.
struct Frame {
  cv::Mat image, mask;
  cv::Point2f centre;
  float deg;
};
Frame turntable(int i) {
  Frame f;
  f.image = dtt::test::clutter({320, 240}, 100 + i);
  f.deg = 4.0f * i;
  f.centre = cv::Point2f(150 + 10 * std::sin(i * 0.3f), 120 + 5 * std::cos(i * 0.2f));
  dtt::test::drawArrow(f.image, f.centre, f.deg, 1.0f, kArrow, &f.mask);
  return f;
}

int keptOver(float min_difference, int frames) {
  dtt::OnlineOptions o;
  o.min_difference = min_difference;
  dtt::OnlineLearner l(dtt::Model(), "arrow", o);
  for (int i = 0; i < frames; ++i) l.learn(turntable(i).image, turntable(i).mask, i);
  return l.templates();
}

TEST(OnlineLearning, KeptCountFallsAsMinDifferenceRises) {
  std::vector<int> kept;
  for (float d : {2.0f, 6.0f, 15.0f, 30.0f}) kept.push_back(keptOver(d, 46));
  std::printf("kept of 46 frames at min-difference 2/6/15/30 %%: %d %d %d %d\n", kept[0], kept[1], kept[2], kept[3]);
  for (size_t i = 1; i < kept.size(); ++i) EXPECT_LE(kept[i], kept[i - 1]);
  EXPECT_LT(kept.back(), kept.front()) << "the rule must drop more as it gets stricter";
  EXPECT_GT(kept.back(), 0);
  EXPECT_LT(kept[1], 46) << "at 6 % neighbouring frames (4 degrees apart) must often be near duplicates";
}

TEST(OnlineLearning, StillObjectAddsOneTemplate) {
  dtt::OnlineLearner l(dtt::Model(), "arrow", dtt::OnlineOptions());
  const Frame f = turntable(3);
  const dtt::OnlineStep first = l.learn(f.image, f.mask, 0);
  EXPECT_EQ(first.outcome, dtt::OnlineStep::Kept);
  EXPECT_FLOAT_EQ(first.difference, 100.0f);
  for (int i = 1; i < 10; ++i) {
    const dtt::OnlineStep s = l.learn(f.image, f.mask, i);
    EXPECT_EQ(s.outcome, dtt::OnlineStep::Similar) << "frame " << i;
    EXPECT_LT(s.difference, 1.0f);
  }
  EXPECT_EQ(l.templates(), 1);
}

TEST(OnlineLearning, DetectsHeldOutFramesOfTheTurntable) {
  // Learn from the even frames (a full turn at 8 degrees), detect on the odd ones.
  dtt::OnlineLearner l(dtt::Model(), "arrow", dtt::OnlineOptions());
  for (int i = 0; i < 90; i += 2) l.learn(turntable(i).image, turntable(i).mask, i);
  ASSERT_GT(l.templates(), 10);
  const dtt::Matcher matcher(std::make_shared<dtt::Model>(l.model()));
  dtt::MatchOptions mo;
  mo.threshold = 80;
  int found = 0, tested = 0;
  for (int i = 1; i < 90; i += 6) {
    const Frame f = turntable(i);
    const auto matches = matcher.detect(f.image, mo);
    ++tested;
    if (matches.empty()) continue;
    const cv::Rect truth = cv::boundingRect(f.mask);
    const cv::Rect got = matches[0].box;
    const double iou = double((truth & got).area()) / (truth | got).area();
    found += iou >= 0.5;
  }
  std::printf("held-out turntable frames found (IoU >= 0.5): %d of %d, %d templates\n", found, tested, l.templates());
  EXPECT_GE(found, tested - 1);
}

TEST(OnlineLearning, KeepsOtherObjectsAndItsOwnTemplates) {
  dtt::Model m = dtt::test::arrowModel(kArrow, {0, 90, 30}, {1, 1, 1});
  m.objects[0].name = "first";
  const size_t before = m.templates.size();
  dtt::OnlineLearner l(m, "arrow", dtt::OnlineOptions());
  EXPECT_EQ(l.objectId(), 1);
  EXPECT_EQ(l.templates(), 0);
  for (int i = 0; i < 10; ++i) l.learn(turntable(i * 5).image, turntable(i * 5).mask, i);
  EXPECT_GT(l.templates(), 0);
  EXPECT_EQ(l.model().templateCount(0), static_cast<int>(before));
  EXPECT_EQ(dtt::validateModel(l.model()), "");
  // Learning the same object again goes on from what it has.
  dtt::OnlineLearner again(l.model(), "arrow", dtt::OnlineOptions());
  EXPECT_EQ(again.templates(), l.templates());
  EXPECT_EQ(again.learn(turntable(0).image, turntable(0).mask).outcome, dtt::OnlineStep::Similar);
  // Removing it renumbers the rest.
  dtt::Model r = l.model();
  EXPECT_EQ(dtt::removeObjectTemplates(r, 1), l.templates());
  EXPECT_EQ(r.templates.size(), before);
  for (size_t i = 0; i < r.templates.size(); ++i) EXPECT_EQ(r.templates[i].id, static_cast<int>(i));
  EXPECT_EQ(dtt::validateModel(r), "");
}

TEST(OnlineLearning, BadRegionsAndLimits) {
  dtt::OnlineOptions o;
  o.max_templates = 2;
  dtt::OnlineLearner l(dtt::Model(), "arrow", o);
  const Frame f = turntable(0);
  EXPECT_EQ(l.learn(cv::Mat(), f.mask).outcome, dtt::OnlineStep::NoRegion);
  EXPECT_EQ(l.learn(f.image, cv::Mat::zeros(f.mask.size(), CV_8U)).outcome, dtt::OnlineStep::NoRegion);
  EXPECT_EQ(l.learn(f.image, cv::Mat::zeros(10, 10, CV_8U)).outcome, dtt::OnlineStep::NoRegion);
  cv::Mat tiny = cv::Mat::zeros(f.mask.size(), CV_8U);
  tiny(cv::Rect(10, 10, 5, 40)).setTo(255);
  EXPECT_EQ(l.learn(f.image, tiny).outcome, dtt::OnlineStep::NoRegion);
  cv::Mat flat(f.image.size(), CV_8UC3, cv::Scalar(90, 90, 90));
  EXPECT_EQ(l.learn(flat, f.mask).outcome, dtt::OnlineStep::Weak);
  cv::Mat f32;
  f.image.convertTo(f32, CV_32F);
  EXPECT_EQ(l.learn(f32, f.mask).outcome, dtt::OnlineStep::NoRegion);
  EXPECT_EQ(l.learn(f.image, f.mask).outcome, dtt::OnlineStep::Kept);
  EXPECT_EQ(l.learn(turntable(20).image, turntable(20).mask).outcome, dtt::OnlineStep::Kept);
  EXPECT_EQ(l.learn(turntable(40).image, turntable(40).mask).outcome, dtt::OnlineStep::Full);
  EXPECT_THROW(dtt::OnlineLearner(dtt::Model(), "", o), std::invalid_argument);
}

TEST(Regions, RectanglesPolygonsAndMissingFrames) {
  const dtt::Region r = dtt::parseRegion("10,20,30,40", "x");
  EXPECT_TRUE(r.present());
  EXPECT_EQ(r.box(), cv::Rect2d(10, 20, 30, 40));
  const dtt::Region p = dtt::parseRegion("492.76,401.5 492.77,447.5\t539.8,447.5,539.8,401.5", "x");
  ASSERT_EQ(p.polygon.size(), 4u);
  EXPECT_NEAR(p.box().width, 47.04, 1e-3);
  const cv::Mat m = p.mask({640, 480});
  EXPECT_NEAR(cv::countNonZero(m), 47 * 46, 150);
  EXPECT_FALSE(dtt::parseRegion("nan,nan,nan,nan", "x").present());
  EXPECT_FALSE(dtt::parseRegion("0,0,0,0", "x").present());
  EXPECT_FALSE(dtt::parseRegion("0,0,0,0,0,0,0,0", "x").present());
  EXPECT_FALSE(dtt::parseRegion("5,5,-3,4", "x").present());
  try {
    dtt::parseRegion("1,2,3", "clip.txt:7");
    FAIL();
  } catch (const dtt::RegionError& e) {
    EXPECT_NE(std::string(e.what()).find("clip.txt:7: expected 4 numbers"), std::string::npos) << e.what();
  }
  EXPECT_THROW(dtt::parseRegion("1,2,x,4", "x"), dtt::RegionError);
  cv::Rect rect;
  EXPECT_TRUE(dtt::parseRect("1,2,30,40", rect));
  EXPECT_EQ(rect, cv::Rect(1, 2, 30, 40));
  for (const char* bad : {"", "1,2,3", "1,2,3,4,5", "1,2,0,4", "-1,2,3,4", "a,b,c,d", "1,2,3,99999999"})
    EXPECT_FALSE(dtt::parseRect(bad, rect)) << bad;
}

TEST(Regions, FileErrorsNameTheFileAndLine) {
  const std::string path = ::testing::TempDir() + "regions.txt";
  std::ofstream(path) << "1,2,3,4\n\n5,6,7,8\n";
  try {
    dtt::loadRegions(path);
    FAIL() << "a blank line inside the file is an error";
  } catch (const dtt::RegionError&) {
  }
  std::ofstream(path) << "1,2,3,4\nnan,nan,nan,nan\n5,6,7,8\n\n\n";
  const auto r = dtt::loadRegions(path);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_FALSE(r[1].present());
  std::ofstream(path) << "1,2,3,4\n1,2\n";
  try {
    dtt::loadRegions(path);
    FAIL();
  } catch (const dtt::RegionError& e) {
    EXPECT_NE(std::string(e.what()).find("regions.txt:2:"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "";
  EXPECT_THROW(dtt::loadRegions(path), dtt::RegionError);
  EXPECT_THROW(dtt::loadRegions(path + ".missing"), dtt::RegionError);
}

}  // namespace
