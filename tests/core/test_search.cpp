// First-match search (MatchOptions::search): objects tried one after the other in the given
// order, stopping at the first with a match above the threshold.
#include "dtt/matcher.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <memory>

namespace {

// A ring with a square notch: nothing like the arrow.
void drawRing(cv::Mat& img, cv::Point c, cv::Mat* mask = nullptr) {
  cv::circle(img, c, 30, cv::Scalar(40, 60, 200), 9, cv::LINE_AA);
  cv::rectangle(img, cv::Rect(c.x + 18, c.y - 6, 16, 12), cv::Scalar(150, 150, 150), cv::FILLED);
  if (mask) {
    *mask = cv::Mat::zeros(img.size(), CV_8U);
    cv::circle(*mask, c, 35, cv::Scalar(255), cv::FILLED);
  }
}

std::shared_ptr<dtt::Model> twoObjects() {
  auto m = std::make_shared<dtt::Model>(dtt::test::arrowModel(80, {0, 0, 1}, {1, 1, 1}));
  cv::Mat view(140, 140, CV_8UC3, cv::Scalar(150, 150, 150)), mask;
  drawRing(view, {70, 70}, &mask);
  const int ring = m->addObject("ring", "synthetic");
  dtt::trainFromImage(*m, ring, view, mask, dtt::TrainOptions());
  return m;
}

cv::Mat scene(bool arrow, bool ring) {
  cv::Mat img = dtt::test::clutter({360, 240}, 5);
  if (arrow) dtt::test::drawArrow(img, {100, 120}, 0, 1, 80);
  if (ring) drawRing(img, {270, 120});
  return img;
}

std::vector<std::string> names(const dtt::Model& m, const std::vector<dtt::Match>& matches) {
  std::vector<std::string> out;
  for (const dtt::Match& x : matches) out.push_back(m.objects[x.object_id].name);
  return out;
}

TEST(FirstMatch, StopsAtTheFirstObjectThatPasses) {
  const auto model = twoObjects();
  const dtt::Matcher matcher(model);
  const cv::Mat ring_only = scene(false, true);
  auto pyr = dtt::buildPyramid(ring_only, model->params);
  dtt::MatchOptions all;
  all.threshold = 85;
  dtt::MatchTimings t_all;
  const auto best = matcher.match(*pyr, all, &t_all);
  ASSERT_FALSE(best.empty());
  EXPECT_EQ(t_all.objects_tried, 2);
  for (const auto& n : names(*model, best)) EXPECT_EQ(n, "ring");

  dtt::MatchOptions first = all;
  first.search = dtt::SearchMode::FirstMatch;
  // The ring ranked first: one object tried, the same detections as best-match search.
  first.objects = {1, 0};
  dtt::MatchTimings t;
  const auto a = matcher.match(*pyr, first, &t);
  EXPECT_EQ(t.objects_tried, 1);
  ASSERT_EQ(a.size(), best.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].template_id, best[i].template_id);
    EXPECT_EQ(a[i].x, best[i].x);
    EXPECT_EQ(a[i].y, best[i].y);
    EXPECT_FLOAT_EQ(a[i].score, best[i].score);
  }
  // The arrow first: it finds nothing, so the ring is tried next.
  first.objects = {0, 1};
  const auto b = matcher.match(*pyr, first, &t);
  EXPECT_EQ(t.objects_tried, 2);
  EXPECT_EQ(b.size(), best.size());
  // Model order when no objects are given.
  first.objects.clear();
  (void)matcher.match(*pyr, first, &t);
  EXPECT_EQ(t.objects_tried, 2);
}

TEST(FirstMatch, BothPresentGivesOnlyTheFirst) {
  const auto model = twoObjects();
  const dtt::Matcher matcher(model);
  auto pyr = dtt::buildPyramid(scene(true, true), model->params);
  dtt::MatchOptions o;
  o.threshold = 85;
  const auto both = names(*model, matcher.match(*pyr, o));
  EXPECT_NE(std::find(both.begin(), both.end(), "arrow"), both.end());
  EXPECT_NE(std::find(both.begin(), both.end(), "ring"), both.end());
  o.search = dtt::SearchMode::FirstMatch;
  dtt::MatchTimings t;
  for (const auto& n : names(*model, matcher.match(*pyr, o, &t))) EXPECT_EQ(n, "arrow");
  EXPECT_EQ(t.objects_tried, 1);
  o.objects = {1};
  for (const auto& n : names(*model, matcher.match(*pyr, o, &t))) EXPECT_EQ(n, "ring");
  // Nothing anywhere: every object tried, nothing found.
  auto empty = dtt::buildPyramid(scene(false, false), model->params);
  o.objects.clear();
  EXPECT_TRUE(matcher.match(*empty, o, &t).empty());
  EXPECT_EQ(t.objects_tried, 2);
}

}  // namespace
