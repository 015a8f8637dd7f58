// First-match search (MatchOptions::search): objects tried one after the other in the given
// order, stopping at the first with a match above the threshold.
#include "dtt/matcher.hpp"
#include "dtt/rank.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <limits>
#include <memory>
#include <set>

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

// MatchOptions::regions: only matches in a region, and exactly those of the whole frame there
// (the coarsest-level pruning loses none).
TEST(Regions, OnlyMatchesInTheRegionsAndAllOfThem) {
  const auto model = twoObjects();
  const dtt::Matcher matcher(model);
  auto pyr = dtt::buildPyramid(scene(true, true), model->params);
  dtt::MatchOptions o;
  o.threshold = 80;
  const auto all = matcher.match(*pyr, o);
  ASSERT_FALSE(all.empty());
  const cv::Rect2d around_ring(220, 70, 100, 100), nowhere(0, 0, 30, 30);
  for (const std::vector<cv::Rect2d>& regions : std::vector<std::vector<cv::Rect2d>>{{around_ring}, {nowhere},
                                                                                      {nowhere, around_ring}}) {
    o.regions = regions;
    const auto in = matcher.match(*pyr, o);
    std::vector<dtt::Match> want;
    for (const auto& m : all)
      if (std::any_of(regions.begin(), regions.end(), [&](const cv::Rect2d& r) { return dtt::inRegion(m.box, r); }))
        want.push_back(m);
    ASSERT_EQ(in.size(), want.size()) << regions.size() << " regions";
    EXPECT_EQ(want.empty(), regions.size() == 1 && regions[0] == nowhere);
    for (size_t i = 0; i < in.size(); ++i) {
      EXPECT_EQ(in[i].template_id, want[i].template_id);
      EXPECT_EQ(in[i].x, want[i].x);
      EXPECT_EQ(in[i].y, want[i].y);
    }
    for (const auto& n : names(*model, in)) EXPECT_EQ(n, "ring");
  }
  EXPECT_TRUE(dtt::inRegion(cv::Rect(0, 0, 10, 10), cv::Rect2d(5, 0, 100, 100)));   // half of the box
  EXPECT_FALSE(dtt::inRegion(cv::Rect(0, 0, 10, 10), cv::Rect2d(6, 0, 100, 100)));  // less than half
  EXPECT_TRUE(dtt::inRegion(cv::Rect(0, 0, 100, 100), cv::Rect2d(10, 10, 20, 20)));  // holds the region
}

// Many random regions, small, large and at the borders, on two- and three-level pyramids, give
// exactly the whole frame's matches that lie in them (the coarsest-level pruning loses none),
// also from a pyramid of only the regions' search area (frame coordinates, the same scores).
TEST(Regions, RandomRegionsGiveTheWholeFramesMatchesThere) {
  for (const std::vector<int>& T : std::vector<std::vector<int>>{{5, 8}, {4, 8, 8}}) {
    dtt::Params params;
    params.T = T;
    const auto model = std::make_shared<dtt::Model>(dtt::test::arrowModel(80, {0, 330, 30}, {1, 1, 1}, params));
    const dtt::Matcher matcher(model);
    cv::Mat img = dtt::test::clutter({480, 360}, 9);
    for (int i = 0; i < 5; ++i) dtt::test::drawArrow(img, cv::Point2f(60.0f + 90.0f * i, 80.0f + 50.0f * (i % 4)), 60.0f * i, 1, 80);
    auto pyr = dtt::buildPyramid(img, model->params);
    dtt::MatchOptions o;
    o.threshold = 55;  // the arrows and clutter matches all over the frame
    const auto all = matcher.match(*pyr, o);
    ASSERT_GT(all.size(), 20u);
    dtt::PyramidBuilder builder(model->params);
    int parts = 0;  // trials whose area is a proper part of the frame
    cv::RNG rng(21);
    for (int trial = 0; trial < 40; ++trial) {
      o.regions.clear();
      for (int n = rng.uniform(1, 3); n > 0; --n) {
        const double w = rng.uniform(10, 300), h = rng.uniform(10, 250);
        o.regions.emplace_back(rng.uniform(-40.0, 480.0 - w / 2), rng.uniform(-40.0, 360.0 - h / 2), w, h);
      }
      const auto in = matcher.match(*pyr, o);
      std::vector<dtt::Match> want;
      for (const auto& m : all)
        if (std::any_of(o.regions.begin(), o.regions.end(), [&](const cv::Rect2d& r) { return dtt::inRegion(m.box, r); }))
          want.push_back(m);
      ASSERT_EQ(in.size(), want.size()) << "pyramid of " << T.size() << " levels, trial " << trial;
      for (size_t i = 0; i < in.size(); ++i) {
        EXPECT_EQ(in[i].template_id, want[i].template_id);
        EXPECT_EQ(in[i].x, want[i].x);
        EXPECT_EQ(in[i].y, want[i].y);
        EXPECT_FLOAT_EQ(in[i].score, want[i].score);
      }
      const cv::Rect area = dtt::searchArea(*model, img.size(), o.regions);
      ASSERT_FALSE(area.empty());
      ASSERT_TRUE((area & cv::Rect(cv::Point(), img.size())) == area);
      parts += area.area() < img.size().area();
      const auto part = builder.build(img, nullptr, cv::Mat(), area);
      ASSERT_EQ(part->origin, area.tl());
      ASSERT_EQ(part->size(), area.size());
      const auto cut = matcher.match(*part, o);
      ASSERT_EQ(cut.size(), want.size()) << "area " << area << ", pyramid of " << T.size() << " levels, trial " << trial;
      for (size_t i = 0; i < cut.size(); ++i) {
        EXPECT_EQ(cut[i].template_id, want[i].template_id);
        EXPECT_EQ(cut[i].x, want[i].x);
        EXPECT_EQ(cut[i].y, want[i].y);
        EXPECT_EQ(cut[i].box, want[i].box);
        EXPECT_FLOAT_EQ(cut[i].score, want[i].score);
        EXPECT_FLOAT_EQ(cut[i].rbox.center.x, want[i].rbox.center.x);
      }
    }
    EXPECT_GT(parts, 10) << "pyramid of " << T.size() << " levels: the trials must test parts of the frame";
    // A small region needs a small part: the templates' extent and the filters' reach around it.
    const cv::Size big(960, 720);
    const cv::Rect small = dtt::searchArea(*model, big, {cv::Rect2d(200, 150, 40, 40)});
    EXPECT_LT(small.area() * 4, big.area()) << small;
    EXPECT_TRUE(small.contains({200, 150}) && small.contains({239, 189})) << small;
  }
  // No regions, or none a template can lie in: the whole frame.
  const auto model = std::make_shared<dtt::Model>(dtt::test::arrowModel(80, {0}, {1}));
  EXPECT_EQ(dtt::searchArea(*model, {320, 240}, {}), cv::Rect(0, 0, 320, 240));
  EXPECT_EQ(dtt::searchArea(*model, {320, 240}, {cv::Rect2d(10, 10, 0, 0)}), cv::Rect(0, 0, 320, 240));
}

// The border searchArea adds: inside a part of the frame, that far from its cut edges, every
// level's orientations and spread bitmasks equal the whole frame's.
TEST(Regions, APartsMapsEqualTheWholeFramesAwayFromItsEdges) {
  for (const std::vector<int>& T : std::vector<std::vector<int>>{{5, 8}, {4, 8, 8}, {5, 8, 8}}) {
    dtt::Params params;
    params.T = T;
    const auto model = std::make_shared<dtt::Model>(dtt::test::arrowModel(80, {0}, {1}, params));
    const dtt::SearchExtents e = dtt::searchExtents(*model);
    cv::Mat img = dtt::test::clutter({640, 480}, 12);
    const auto whole = dtt::buildPyramid(img, params);
    dtt::PyramidBuilder builder(params);
    cv::RNG rng(8);
    for (int trial = 0; trial < 12; ++trial) {
      const int x = rng.uniform(0, 400) / e.align * e.align, y = rng.uniform(0, 300) / e.align * e.align;
      const cv::Rect area(x, y, rng.uniform(120, 640 - x), rng.uniform(120, 480 - y));
      const auto part = builder.build(img, nullptr, cv::Mat(), area);
      for (size_t l = 0; l < T.size(); ++l) {
        const int s = 1 << l, b = (e.border + s - 1) / s;  // the border in this level's pixels
        const dtt::LevelMaps& pl = part->levels[l];
        const cv::Point at(x / s, y / s);
        // The cut edges only: where the part meets the frame's edge, the maps match up to it.
        const int x0 = x > 0 ? b : 0, y0 = y > 0 ? b : 0;
        const int x1 = area.br().x < img.cols ? pl.size.width - b : pl.size.width;
        const int y1 = area.br().y < img.rows ? pl.size.height - b : pl.size.height;
        ASSERT_LT(x0, x1);
        ASSERT_LT(y0, y1);
        const cv::Rect inner(x0, y0, x1 - x0, y1 - y0);
        const cv::Rect there = inner + at;
        EXPECT_EQ(cv::countNonZero(pl.quantized(inner) != whole->levels[l].quantized(there)), 0)
            << "level " << l << " of " << T.size() << ", area " << area;
        EXPECT_EQ(cv::countNonZero(pl.spread(inner) != whole->levels[l].spread(there)), 0)
            << "level " << l << " of " << T.size() << ", area " << area;
      }
    }
  }
}

// Maps asked for search by search (dtt::PyramidSource): the same matches as the whole frame's
// pyramid, for every search mode, from parts of the frame; first-match asks for one object's
// templates' area at a time.
TEST(Regions, BuildingTheMapsEachSearchReadsGivesTheWholeFramesMatches) {
  const auto model = twoObjects();
  const dtt::Matcher matcher(model);
  cv::Mat img = dtt::test::clutter({640, 480}, 6);
  dtt::test::drawArrow(img, {120, 140}, 0, 1, 80);
  drawRing(img, {470, 330});
  drawRing(img, {150, 380});
  const auto whole = dtt::buildPyramid(img, model->params);
  dtt::PyramidBuilder builder(model->params);
  using R = dtt::RegionRanking;
  cv::RNG rng(4);
  int parts = 0;
  size_t compared = 0;
  for (int trial = 0; trial < 24; ++trial) {
    dtt::MatchOptions o;
    o.threshold = 70;
    o.search = trial % 3 == 0 ? dtt::SearchMode::All : trial % 3 == 1 ? dtt::SearchMode::FirstMatch : dtt::SearchMode::Ranked;
    o.rank_confidence = trial % 2 ? 0.0f : 0.7f;
    std::vector<R> rankings;
    for (int n = rng.uniform(1, 3); n > 0; --n) {
      // Around one of the three objects, off centre.
      const cv::Point2d c = std::vector<cv::Point2d>{{120, 140}, {470, 330}, {150, 380}}[rng.uniform(0, 3)];
      const double w = rng.uniform(40, 200), h = rng.uniform(40, 200);
      const cv::Rect2d box(c.x + rng.uniform(-50.0, 50.0) - w / 2, c.y + rng.uniform(-50.0, 50.0) - h / 2, w, h);
      rankings.push_back(rng.uniform(0, 2) ? R{box, {{"ring", 0.6f}, {"arrow", 0.4f}}} : R{box, {{"arrow", 0.9f}}});
      if (o.search == dtt::SearchMode::All) o.regions.push_back(box);
    }
    std::vector<cv::Rect> asked;
    const dtt::PyramidSource build = dtt::buildingSource(builder, img);
    const dtt::PyramidSource source = [&](const cv::Rect& area) {
      asked.push_back(area);
      return build(area);
    };
    const auto want = dtt::matchRanked(matcher, *whole, o, rankings);
    const auto got = dtt::matchRanked(matcher, source, img.size(), o, rankings);
    ASSERT_EQ(got.size(), want.size()) << "trial " << trial;
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].template_id, want[i].template_id) << "trial " << trial;
      EXPECT_EQ(got[i].x, want[i].x);
      EXPECT_EQ(got[i].y, want[i].y);
      EXPECT_EQ(got[i].box, want[i].box);
      EXPECT_FLOAT_EQ(got[i].score, want[i].score);
    }
    ASSERT_FALSE(asked.empty());
    for (const cv::Rect& a : asked) parts += a.area() < img.size().area();
    if (o.search == dtt::SearchMode::FirstMatch) {
      for (const cv::Rect& a : asked)  // one object's templates each time: within all objects' area
        EXPECT_EQ(a & dtt::rankedSearchArea(matcher, img.size(), o, rankings), a);
    }
    compared += want.size();
  }
  EXPECT_GT(parts, 10) << "most searches read only part of the frame";
  EXPECT_GT(compared, 10u) << "the regions hold matches to compare";
  // A source that gives no maps is refused; areas are cut to the image, and none = all of it.
  dtt::MatchOptions o;
  EXPECT_THROW(dtt::matchRanked(matcher, [](const cv::Rect&) { return nullptr; }, img.size(), o, {}),
               std::invalid_argument);
  EXPECT_EQ(builder.build(img, nullptr, cv::Mat(), cv::Rect(600, 440, 200, 200))->size(), cv::Size(40, 40));
  EXPECT_EQ(builder.build(img, nullptr, cv::Mat(), cv::Rect(600, 440, 200, 200))->origin, cv::Point(600, 440));
  EXPECT_EQ(builder.build(img, nullptr, cv::Mat(), cv::Rect(700, 500, 10, 10))->size(), img.size());
  EXPECT_EQ(builder.build(img, nullptr, cv::Mat(), cv::Rect(-5, -5, 0, 0))->origin, cv::Point());
}

// Rankings of regions: first-match runs region by region, each in its own order; ranked
// search keeps each object to the regions that list it.
TEST(Regions, FirstMatchAndRankedFollowEachRegionsRanking) {
  const auto model = twoObjects();
  const dtt::Matcher matcher(model);
  auto pyr = dtt::buildPyramid(scene(true, true), model->params);
  using R = dtt::RegionRanking;
  const cv::Rect2d around_arrow(40, 60, 130, 120), around_ring(220, 70, 100, 100);
  dtt::MatchOptions o;
  o.threshold = 85;
  o.search = dtt::SearchMode::FirstMatch;
  // The arrow's region ranks the ring first: nothing there, so the arrow is tried next.
  const std::vector<R> rankings = {R{around_arrow, {{"ring", 0.6f}, {"arrow", 0.4f}}}, R{around_ring, {{"ring", 0.9f}}}};
  dtt::MatchTimings t;
  const auto found = dtt::matchRanked(matcher, *pyr, o, rankings, &t);
  std::set<std::string> got;
  for (const auto& n : names(*model, found)) got.insert(n);
  EXPECT_EQ(got, (std::set<std::string>{"arrow", "ring"}));
  EXPECT_EQ(t.objects_tried, 3) << "ring and arrow in the first region, the ring in the second";
  // A whole-frame ranking: one search over the frame, in its order.
  const auto whole = dtt::matchRanked(matcher, *pyr, o, {R{cv::Rect2d(), {{"ring", 1.0f}}}}, &t);
  EXPECT_EQ(t.objects_tried, 1);
  for (const auto& n : names(*model, whole)) EXPECT_EQ(n, "ring");
  // Ranked: the arrow only where a region lists it.
  o.search = dtt::SearchMode::Ranked;
  const auto ranked = dtt::matchRanked(matcher, *pyr, o, {R{around_ring, {{"arrow", 0.5f}}}}, &t);
  EXPECT_TRUE(ranked.empty()) << "no arrow around the ring";
  const auto ranked2 = dtt::matchRanked(matcher, *pyr, o, {R{around_arrow, {{"arrow", 0.5f}}}}, &t);
  ASSERT_FALSE(ranked2.empty());
  for (const auto& n : names(*model, ranked2)) EXPECT_EQ(n, "arrow");
  // No ranking: the searches as they were.
  o.search = dtt::SearchMode::FirstMatch;
  EXPECT_EQ(dtt::matchRanked(matcher, *pyr, o, {}).size(), matcher.match(*pyr, o).size());
}

// MatchOptions::rank_confidence: a match ends first-match search only once the objects tried
// hold that share of the ranking's scores; the matches of every object tried are kept.
TEST(Regions, RankConfidenceGoesOnPastAnUnsureFirstObject) {
  const auto model = twoObjects();
  const dtt::Matcher matcher(model);
  auto pyr = dtt::buildPyramid(scene(true, true), model->params);
  using R = dtt::RegionRanking;
  const cv::Rect2d both(20, 20, 320, 200);  // a region holding the arrow and the ring
  dtt::MatchOptions o;
  o.threshold = 85;
  o.search = dtt::SearchMode::FirstMatch;
  auto objectsFound = [&](const std::vector<R>& r, float confidence, int& tried) {
    o.rank_confidence = confidence;
    dtt::MatchTimings t;
    std::set<std::string> got;
    for (const auto& n : names(*model, dtt::matchRanked(matcher, *pyr, o, r, &t))) got.insert(n);
    tried = t.objects_tried;
    return got;
  };
  const std::set<std::string> arrow{"arrow"}, arrow_and_ring{"arrow", "ring"};
  int tried = 0;
  const std::vector<R> unsure = {R{both, {{"arrow", 0.6f}, {"ring", 0.4f}}}};
  EXPECT_EQ(objectsFound(unsure, 0.0f, tried), arrow) << "the paper's rule: the first match ends it";
  EXPECT_EQ(tried, 1);
  EXPECT_EQ(objectsFound(unsure, 0.5f, tried), arrow) << "0.6 of the scores tried is enough for 0.5";
  EXPECT_EQ(tried, 1);
  EXPECT_EQ(objectsFound(unsure, 0.7f, tried), arrow_and_ring) << "0.6 is not enough for 0.7: the ring is tried too";
  EXPECT_EQ(tried, 2);
  EXPECT_EQ(objectsFound({R{both, {{"arrow", 0.8f}, {"ring", 0.2f}}}}, 0.7f, tried), arrow);
  EXPECT_EQ(tried, 1);
  // Shares of the listed scores: a ranking trimmed to one object is sure of it.
  EXPECT_EQ(objectsFound({R{both, {{"arrow", 0.3f}}}}, 0.9f, tried), arrow);
  EXPECT_EQ(tried, 1);
  // The same over the whole frame.
  EXPECT_EQ(objectsFound({R{cv::Rect2d(), {{"arrow", 0.6f}, {"ring", 0.4f}}}}, 0.7f, tried), arrow_and_ring);
  EXPECT_EQ(tried, 2);
  // max_detections holds over every object tried.
  o.rank_confidence = 0.7f;
  o.max_detections = 1;
  EXPECT_EQ(dtt::matchRanked(matcher, *pyr, o, unsure).size(), 1u);
  o.max_detections = 0;
  // Nothing passes: every object tried, as before.
  auto empty = dtt::buildPyramid(scene(false, false), model->params);
  o.rank_confidence = 0.7f;
  dtt::MatchTimings t;
  EXPECT_TRUE(dtt::matchRanked(matcher, *empty, o, unsure, &t).empty());
  EXPECT_EQ(t.objects_tried, 2);
  for (float bad : {-0.1f, 1.5f, std::numeric_limits<float>::quiet_NaN()}) {
    o.rank_confidence = bad;
    EXPECT_THROW(dtt::matchRanked(matcher, *pyr, o, unsure), std::invalid_argument) << bad;
  }
}

}  // namespace
