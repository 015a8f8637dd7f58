// Training: ranges, the 6% rule, automatic masks, feature selection, and pose from a match.
#include "dtt/gradient.hpp"
#include "dtt/train.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <cstdlib>

namespace {

TEST(Range, ValuesIncludeBothEnds) {
  EXPECT_EQ((dtt::Range{0, 360, 10}).values().size(), 37u);
  EXPECT_FLOAT_EQ((dtt::Range{0, 360, 10}).values().back(), 360);
  EXPECT_EQ((dtt::Range{1, 1, 1}).values(), std::vector<float>{1.0f});
  EXPECT_EQ((dtt::Range{-180, 180, 7.5f}).values().size(), 49u);
  const auto v = (dtt::Range{0.8f, 1.2f, 0.1f}).values();
  ASSERT_EQ(v.size(), 5u) << "float steps must not lose the last value";
  EXPECT_NEAR(v.back(), 1.2f, 1e-5f);
  EXPECT_EQ((dtt::Range{0, 0, 1}).values().size(), 1u);
}

dtt::TrainStats trainArrow(const dtt::Range& rotations, dtt::Model& model) {
  model = dtt::Model();
  const int obj = model.addObject("arrow");
  dtt::TrainOptions opt;
  opt.rotations = rotations;
  const auto v = dtt::test::arrowTrainView(80);
  return dtt::trainFromImage(model, obj, v.image, v.mask, opt);
}

TEST(Training, SingleViewKeepsExactlyOneTemplate) {
  dtt::Model m;
  const auto st = trainArrow({0, 0, 1}, m);
  EXPECT_EQ(st.generated, 1);
  EXPECT_EQ(st.kept, 1);
  ASSERT_EQ(m.templates.size(), 1u);
  const auto& t = m.templates[0];
  EXPECT_EQ(t.id, 0);
  EXPECT_EQ(t.object_id, 0);
  EXPECT_EQ(t.view_id, 0);
  EXPECT_EQ(t.rotation, 0);
  EXPECT_EQ(t.scale, 1);
  ASSERT_EQ(t.levels.size(), 2u);
  // Features lie inside each level's extent; the box fits the arrow.
  for (const auto& l : t.levels)
    for (const auto& f : l.features) {
      EXPECT_LT(f.x, l.width);
      EXPECT_LT(f.y, l.height);
      EXPECT_LT(f.label, 8);
    }
  const auto v = dtt::test::arrowTrainView(80);
  EXPECT_EQ(t.box.size(), v.box.size());
}

TEST(Training, SixPercentRuleDropsNearDuplicateViews) {
  dtt::Model m;
  const auto st = trainArrow({0, 10, 0.5f}, m);
  std::printf("0:10:0.5 -> %d views, %d kept, %d similar, %d weak\n", st.generated, st.kept,
              st.rejected_similar, st.rejected_weak);
  EXPECT_EQ(st.generated, 21);
  EXPECT_EQ(st.kept + st.rejected_similar + st.rejected_weak, st.generated);
  EXPECT_EQ(static_cast<size_t>(st.kept), m.templates.size());
  EXPECT_GE(st.kept, 1);
  EXPECT_LE(st.kept, st.generated / 3) << "half-degree steps of one view must mostly be duplicates";
  // Kept templates are distinct views, ordered by rotation.
  for (size_t i = 1; i < m.templates.size(); ++i) EXPECT_GT(m.templates[i].rotation, m.templates[i - 1].rotation);
}

TEST(Training, KeptCountDependsOnTheViewsNotOnTheSamplingStep) {
  // The same 10 degrees sampled twice as densely hold the same distinct views, so the 6% rule
  // should keep about as many templates.
  dtt::Model a, b;
  const auto coarse = trainArrow({0, 10, 0.5f}, a);
  const auto fine = trainArrow({0, 10, 0.25f}, b);
  std::printf("kept over 0..10 deg: %d at 0.5 deg steps, %d at 0.25 deg steps\n", coarse.kept, fine.kept);
  EXPECT_LE(fine.kept, coarse.kept + 2);
}

TEST(Training, FullCircleKeepsManyDistinctViews) {
  dtt::Model m;
  const auto st = trainArrow({-180, 180, 20}, m);
  // -180 and 180 are the same view: one of them is a duplicate.
  EXPECT_EQ(st.generated, 19);
  EXPECT_GE(st.kept, 17);
  EXPECT_LE(st.kept, 18);
}

TEST(Training, BadInputsThrow) {
  dtt::Model m;
  const int obj = m.addObject("x");
  const auto v = dtt::test::arrowTrainView(60);
  dtt::TrainOptions opt;
  EXPECT_THROW(dtt::trainFromImage(m, obj, cv::Mat(), v.mask, opt), std::invalid_argument);
  EXPECT_THROW(dtt::trainFromImage(m, obj, v.image, cv::Mat::zeros(v.image.size(), CV_8U), opt),
               std::invalid_argument) << "empty mask";
  EXPECT_THROW(dtt::trainFromImage(m, obj, v.image, v.mask(cv::Rect(0, 0, 10, 10)), opt), std::invalid_argument);
  EXPECT_THROW(dtt::trainFromImage(m, 3, v.image, v.mask, opt), std::invalid_argument);
  EXPECT_TRUE(m.templates.empty());
  // A flat picture has no features: no template, no crash.
  cv::Mat flat(100, 100, CV_8UC3, cv::Scalar::all(90)), mask(100, 100, CV_8U, cv::Scalar(0));
  mask(cv::Rect(30, 30, 40, 40)).setTo(255);
  EXPECT_FALSE(dtt::makeTemplate(flat, mask, dtt::Params(), dtt::FeatureParams()).has_value());
  const auto st = dtt::trainFromImage(m, obj, flat, mask, opt);
  EXPECT_EQ(st.kept, 0);
  EXPECT_EQ(st.rejected_weak, 1);
}

TEST(AutoMask, SegmentsAnObjectOnAUniformBackground) {
  for (int channels : {1, 3}) {
    cv::Mat img(300, 400, CV_8UC3);
    cv::RNG(1).fill(img, cv::RNG::NORMAL, cv::Scalar(200, 205, 210), cv::Scalar::all(3));
    cv::Mat truth;
    dtt::test::drawArrow(img, {190, 160}, 20, 1.5f, 150, &truth);
    if (channels == 1) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
    const cv::Mat mask = dtt::autoMask(img);
    ASSERT_EQ(mask.size(), img.size());
    ASSERT_EQ(mask.type(), CV_8U);
    const double area = cv::countNonZero(mask), want = cv::countNonZero(truth);
    std::printf("autoMask (%d channels): %.0f px vs %.0f px drawn\n", channels, area, want);
    EXPECT_NEAR(area / want, 1.0, 0.05) << "object area off by more than a few percent";
    cv::Mat both = mask & truth;
    EXPECT_GE(cv::countNonZero(both) / want, 0.97) << "the mask misses part of the object";
  }
  // A colour object whose grey level equals the background's is still found.
  cv::Mat img(200, 200, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::circle(img, {100, 100}, 50, cv::Scalar(40, 140, 200), cv::FILLED);
  const double area = cv::countNonZero(dtt::autoMask(img));
  EXPECT_NEAR(area / (CV_PI * 50 * 50), 1.0, 0.04);
  // A plain picture has no object.
  EXPECT_EQ(cv::countNonZero(dtt::autoMask(cv::Mat(50, 60, CV_8UC3, cv::Scalar::all(7)))), 0);
}

// Features of a textured square: quantized orientations and magnitudes of the whole image.
struct Selection {
  std::vector<dtt::Feature> features;
  cv::Rect square;
};

Selection selectOnSquare(bool textured, int num_features) {
  cv::Mat img(260, 260, CV_8UC3);
  cv::RNG(4).fill(img, cv::RNG::NORMAL, cv::Scalar::all(150), cv::Scalar::all(3));
  const cv::Rect sq(30, 30, 200, 200);
  cv::rectangle(img, sq, cv::Scalar(50, 60, 70), cv::FILLED);
  if (textured) {
    cv::RNG rng(8);
    for (int i = 0; i < 120; ++i)
      cv::circle(img, {rng.uniform(45, 215), rng.uniform(45, 215)}, rng.uniform(3, 7),
                 cv::Scalar::all(rng.uniform(140, 250)), cv::FILLED, cv::LINE_AA);
  }
  cv::Mat q, mag, mask = cv::Mat::zeros(img.size(), CV_8U);
  mask(sq).setTo(255);
  dtt::quantizedOrientations(img, 5, 10.0f, 5, q, &mag);
  return {dtt::selectFeatures(q, mag, mask, 30.0f, num_features, 2), sq};
}

TEST(SelectFeatures, SpreadsOverTheWholeObject) {
  const Selection s = selectOnSquare(true, 63);
  ASSERT_GE(s.features.size(), 40u);
  int quadrant[4] = {0, 0, 0, 0}, interior = 0;
  const cv::Point c(s.square.x + s.square.width / 2, s.square.y + s.square.height / 2);
  const cv::Rect inner(s.square.x + 30, s.square.y + 30, s.square.width - 60, s.square.height - 60);
  for (const auto& f : s.features) {
    ++quadrant[(f.x >= c.x) + 2 * (f.y >= c.y)];
    interior += inner.contains({f.x, f.y});
  }
  const int n = static_cast<int>(s.features.size());
  for (int k = 0; k < 4; ++k) EXPECT_GE(quadrant[k], n / 8) << "quadrant " << k << " starved";
  EXPECT_GE(interior, n / 4) << "features only on the border ring";
}

TEST(SelectFeatures, PlainSquareUsesAllFourSides) {
  const Selection s = selectOnSquare(false, 63);
  ASSERT_GE(s.features.size(), 20u);
  int left = 0, right = 0, top = 0, bottom = 0;
  for (const auto& f : s.features) {
    left += std::abs(f.x - s.square.x) <= 3;
    right += std::abs(f.x - s.square.br().x) <= 3;
    top += std::abs(f.y - s.square.y) <= 3;
    bottom += std::abs(f.y - s.square.br().y) <= 3;
  }
  const int n = static_cast<int>(s.features.size());
  for (int side : {left, right, top, bottom}) EXPECT_GE(side, n / 8);
}

TEST(SelectFeatures, RespectsTheFeatureCount) {
  for (int n : {2, 10, 63, 200, 500}) {
    const Selection s = selectOnSquare(true, n);
    EXPECT_LE(s.features.size(), static_cast<size_t>(n)) << n;
    EXPECT_GE(s.features.size(), static_cast<size_t>(n) * 6 / 10) << n << ": far below the budget";
  }
  EXPECT_TRUE(selectOnSquare(true, 0).features.empty());
}

// Fewer features asked for than per_cell (2): the selection must still end. Run in a child
// process with an alarm, so a endless loop fails this test instead of hanging the suite.
TEST(SelectFeaturesDeathTest, OneFeatureTerminates) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        alarm(5);
        const Selection s = selectOnSquare(true, 1);
        std::_Exit(s.features.size() == 1 ? 0 : 3);
      },
      ::testing::ExitedWithCode(0), "")
      << "selectFeatures(num_features=1, per_cell=2) did not return one feature within 5 s (killed by "
         "SIGALRM = endless loop, exit code 3 = wrong count)";
}

TEST(SelectFeatures, MaskCoveringTheWholeImageStillGivesATemplate) {
  // cv::linemod takes features only from the mask's border ring and fails here.
  cv::Mat img = dtt::test::clutter(cv::Size(120, 100), 6);
  cv::Mat full(img.size(), CV_8U, cv::Scalar(255));
  const auto t = dtt::makeTemplate(img, full, dtt::Params(), dtt::FeatureParams());
  ASSERT_TRUE(t.has_value());
  EXPECT_GE(t->levels[0].features.size(), 8u);
}

TEST(EstimatePose, TranslationFollowsTheAnchorThroughTheCamera) {
  dtt::Model m;
  m.addObject("o");
  dtt::Template t;
  t.object_id = 0;
  t.pose.valid = true;
  t.pose.R = cv::Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 1);
  t.pose.t = cv::Vec3d(10, -5, 500);
  t.anchor = cv::Point2f(20, 30);
  t.levels.resize(2);
  m.addTemplate(t);
  m.camera = {true, 500, 400, 320, 240, 640, 480};
  dtt::Match match;
  match.template_id = 0;
  match.x = 100;
  match.y = 50;
  // The anchor lands at (120, 80), on the ray ((120-320)/500, (80-240)/400, 1) = (-0.4, -0.4, 1).
  // The object keeps the template's distance along that ray, and its pose turns by the rotation
  // that takes the template's own ray onto it.
  const dtt::Pose p = dtt::estimatePose(m, match);
  ASSERT_TRUE(p.valid);
  const double dist = cv::norm(t.pose.t);
  const cv::Vec3d to = cv::normalize(cv::Vec3d(-0.4, -0.4, 1)), from = t.pose.t / dist;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p.t[i], to[i] * dist, 1e-9);
  const cv::Matx33d turn = p.R * t.pose.R.t();
  const cv::Vec3d turned = turn * from;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(turned[i], to[i], 1e-9);
  EXPECT_NEAR(cv::determinant(turn), 1.0, 1e-9);
  // The turn is about the axis across both rays: that axis stays put.
  const cv::Vec3d across = cv::normalize(from.cross(to)), kept = turn * across;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(kept[i], across[i], 1e-9);
  // Another camera given explicitly wins over the model's.
  const dtt::Camera other{true, 1000, 1000, 120, 80, 0, 0};
  const dtt::Pose q = dtt::estimatePose(m, match, &other);
  ASSERT_TRUE(q.valid);
  EXPECT_NEAR(q.t[0], 0, 1e-9);
  EXPECT_NEAR(q.t[1], 0, 1e-9);
  EXPECT_NEAR(q.t[2], dist, 1e-9);
  // The match at the template's own origin gives back the template's translation when the
  // camera puts it there: anchor (20, 30) at origin (0, 0) -> u = 20.
  const dtt::Camera centred{true, 500, 500, 20 - 10.0 / 500 * 500, 30 + 5.0 / 500 * 500, 0, 0};
  match.x = 0;
  match.y = 0;
  const dtt::Pose r = dtt::estimatePose(m, match, &centred);
  EXPECT_NEAR(r.t[0], 10, 1e-9);
  EXPECT_NEAR(r.t[1], -5, 1e-9);
  EXPECT_NEAR(r.t[2], 500, 1e-9);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(r.R.val[i], t.pose.R.val[i], 1e-9);
  // No pose, no camera, or a bad template id: invalid.
  m.templates[0].pose.valid = false;
  EXPECT_FALSE(dtt::estimatePose(m, match).valid);
  m.templates[0].pose.valid = true;
  m.camera.valid = false;
  EXPECT_FALSE(dtt::estimatePose(m, match).valid);
  m.camera.valid = true;
  match.template_id = 7;
  EXPECT_FALSE(dtt::estimatePose(m, match).valid);
  match.template_id = -1;
  EXPECT_FALSE(dtt::estimatePose(m, match).valid);
}

}  // namespace
