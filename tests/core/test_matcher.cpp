// Matching synthetic scenes: position, rotation and scale; threads; API contracts.
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <memory>

namespace {

using dtt::test::angleDistance;

constexpr float kArrow = 80;
constexpr float kRotStep = 15;
constexpr float kScaleStep = 0.1f;

// One model for the suite: the arrow at -180..180 deg by 15 and scales 0.8..1.2 by 0.1.
class ArrowMatch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto t0 = std::chrono::steady_clock::now();
    model_ = std::make_shared<dtt::Model>(dtt::test::arrowModel(kArrow, {-180, 180, 15}, {0.8f, 1.2f, 0.1f}));
    std::printf("arrow model: %zu templates, trained in %.0f ms\n", model_->templates.size(),
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  static void TearDownTestSuite() { model_.reset(); }
  static std::shared_ptr<dtt::Model> model_;
};
std::shared_ptr<dtt::Model> ArrowMatch::model_;

struct Placed {
  cv::Point2f centre;
  float deg, scale;
  cv::Rect box;
};

const dtt::Match* bestOverlapping(const std::vector<dtt::Match>& ms, const cv::Rect& box, float min_iou) {
  const dtt::Match* best = nullptr;
  for (const auto& m : ms)
    if (dtt::iou(m.box, box) >= min_iou && (!best || m.score > best->score)) best = &m;
  return best;
}

cv::Point2f centreOf(const cv::Rect& r) { return {r.x + r.width * 0.5f, r.y + r.height * 0.5f}; }

TEST_F(ArrowMatch, TrainingKeptRotationsAndScales) {
  EXPECT_GT(model_->templates.size(), 60u);
  EXPECT_LE(model_->templates.size(), 125u);
  for (const auto& t : model_->templates) {
    EXPECT_EQ(t.object_id, 0);
    EXPECT_GE(t.rotation, -180.0f);
    EXPECT_LE(t.rotation, 180.0f);
    EXPECT_GE(t.scale, 0.8f - 1e-4f);
    EXPECT_LE(t.scale, 1.2f + 1e-4f);
    ASSERT_EQ(t.levels.size(), 2u);
    EXPECT_LE(t.levels[0].features.size(), 63u);
    EXPECT_GE(t.levels[0].features.size(), 8u);
  }
}

// Copies on the training grid (exact rotation and scale) and off it; each must be found at the
// right place, with the rotation and scale within one step.
TEST_F(ArrowMatch, FindsRotatedScaledCopiesAtTheRightPose) {
  cv::Mat scene = dtt::test::clutter(cv::Size(640, 480), 21);
  std::vector<Placed> placed = {
      {{140, 120}, 45, 1.0f, {}},  {{470, 130}, -120, 0.8f, {}}, {{320, 360}, 165, 1.2f, {}},
      {{130, 360}, 37, 0.85f, {}}, {{500, 370}, -98, 1.13f, {}}, {{320, 110}, 172, 0.95f, {}},
  };
  for (Placed& p : placed) p.box = dtt::test::drawArrow(scene, p.centre, p.deg, p.scale, kArrow);
  dtt::Matcher matcher(model_);
  dtt::MatchOptions opt;
  opt.threshold = 65;  // off-grid copies lie up to half a step from the nearest view
  const auto raw = matcher.detect(scene, opt);
  const auto kept = dtt::nms(raw, {0.3f, dtt::NmsMode::PerObject});
  for (const auto& k : kept) {
    const auto& t = model_->templates[k.template_id];
    std::printf("  kept: score %.1f rot %.0f scale %.2f box %d,%d %dx%d\n", k.score, t.rotation, t.scale, k.box.x,
                k.box.y, k.box.width, k.box.height);
  }
  ASSERT_GE(kept.size(), placed.size());
  for (size_t i = 0; i < placed.size(); ++i) {
    const Placed& p = placed[i];
    SCOPED_TRACE("copy " + std::to_string(i) + " at " + std::to_string(p.deg) + " deg, scale " +
                 std::to_string(p.scale));
    const dtt::Match* m = bestOverlapping(kept, p.box, 0.5f);
    ASSERT_NE(m, nullptr) << "not found";
    const auto& t = model_->templates[m->template_id];
    std::printf("copy %zu (%.0f deg, x%.2f): score %.1f, rotation %.0f, scale %.2f, box %d,%d %dx%d vs %d,%d %dx%d\n",
                i, p.deg, p.scale, m->score, t.rotation, t.scale, m->box.x, m->box.y, m->box.width,
                m->box.height, p.box.x, p.box.y, p.box.width, p.box.height);
    EXPECT_LE(angleDistance(t.rotation, p.deg), kRotStep + 1e-3f);
    EXPECT_LE(std::fabs(t.scale - p.scale), kScaleStep + 1e-3f);
    EXPECT_LE(cv::norm(centreOf(m->box) - centreOf(p.box)), 5.0) << "box centre off";
    const bool on_grid = i < 3;
    if (on_grid) {
      // The 6% rule may have dropped this exact view for its neighbour one scale step away,
      // whose box is up to 10% smaller or larger: 4 px on each side of a 60-100 px box.
      EXPECT_LE(std::abs(m->box.x - p.box.x), 4);
      EXPECT_LE(std::abs(m->box.y - p.box.y), 4);
      EXPECT_LE(std::abs(m->box.br().x - p.box.br().x), 4);
      EXPECT_LE(std::abs(m->box.br().y - p.box.br().y), 4);
      EXPECT_GE(m->score, 90.0f);
    } else {
      EXPECT_GE(dtt::iou(m->box, p.box), 0.7f);
    }
  }
  // The best detections are the copies, not clutter.
  for (size_t i = 0; i < placed.size(); ++i) {
    bool is_copy = false;
    for (const Placed& p : placed) is_copy |= dtt::iou(kept[i].box, p.box) >= 0.5f;
    EXPECT_TRUE(is_copy) << "detection " << i << " (score " << kept[i].score << ") at " << kept[i].box
                         << " is not one of the copies";
  }
  for (const auto& m : raw) {
    EXPECT_TRUE(dtt::test::insideImage(*model_, m, scene.size()));
    EXPECT_LE(m.score, 100.0f);
  }
}

TEST_F(ArrowMatch, TwoThreadsGiveExactlyTheSameMatchesAsOne) {
  cv::Mat scene = dtt::test::clutter(cv::Size(500, 400), 8);
  dtt::test::drawArrow(scene, {150, 150}, 30, 1.0f, kArrow);
  dtt::test::drawArrow(scene, {350, 260}, -150, 1.1f, kArrow);
  dtt::Matcher matcher(model_);
  auto pyr = dtt::buildPyramid(scene, model_->params);
  dtt::MatchOptions opt;
  opt.threshold = 60;
  const auto one = matcher.match(*pyr, opt);
  ASSERT_GT(one.size(), 2u);
  for (int threads : {2, 3}) {
    opt.threads = threads;
    const auto many = matcher.match(*pyr, opt);
    ASSERT_EQ(many.size(), one.size()) << threads << " threads";
    for (size_t i = 0; i < one.size(); ++i) {
      EXPECT_EQ(many[i].x, one[i].x) << i;
      EXPECT_EQ(many[i].y, one[i].y) << i;
      EXPECT_EQ(many[i].score, one[i].score) << i;
      EXPECT_EQ(many[i].template_id, one[i].template_id) << i;
      EXPECT_EQ(many[i].box, one[i].box) << i;
    }
  }
}

TEST_F(ArrowMatch, OptionsAndContracts) {
  cv::Mat scene = dtt::test::clutter(cv::Size(300, 300), 4);
  dtt::test::drawArrow(scene, {150, 150}, 0, 1.0f, kArrow);
  dtt::Matcher matcher(model_);
  auto pyr = dtt::buildPyramid(scene, model_->params);
  dtt::MatchOptions opt;
  opt.threshold = 70;
  const auto all = matcher.match(*pyr, opt);
  ASSERT_GE(all.size(), 3u);
  for (size_t i = 1; i < all.size(); ++i) EXPECT_GE(all[i - 1].score, all[i].score) << "not best first";
  opt.max_detections = 2;
  const auto top = matcher.match(*pyr, opt);
  ASSERT_EQ(top.size(), 2u);
  for (size_t i = 0; i < 2; ++i) EXPECT_EQ(top[i].template_id, all[i].template_id);
  opt.max_detections = 0;
  opt.objects = {5};  // no such object: nothing to try
  EXPECT_TRUE(matcher.match(*pyr, opt).empty());
  opt.objects = {0};
  EXPECT_EQ(matcher.match(*pyr, opt).size(), all.size());
  opt.objects.clear();
  opt.threshold = 101;
  EXPECT_THROW(matcher.match(*pyr, opt), std::invalid_argument);
  opt.threshold = 70;
  dtt::Params other = model_->params;
  other.T = {4, 4};
  auto wrong = dtt::buildPyramid(scene, other);
  EXPECT_THROW(matcher.match(*wrong, opt), std::invalid_argument);
  EXPECT_THROW(dtt::Matcher(nullptr), std::invalid_argument);
}

// A template whose score is computed by the scalar reference matches what match() reports.
TEST_F(ArrowMatch, ReportedScoreEqualsScalarScoreAtThePosition) {
  cv::Mat scene = dtt::test::clutter(cv::Size(320, 260), 12);
  dtt::test::drawArrow(scene, {160, 130}, 90, 1.0f, kArrow);
  dtt::Matcher matcher(model_);
  auto pyr = dtt::buildPyramid(scene, model_->params);
  dtt::MatchOptions opt;
  opt.threshold = 70;
  const auto ms = matcher.match(*pyr, opt);
  ASSERT_FALSE(ms.empty());
  for (size_t i = 0; i < std::min<size_t>(ms.size(), 20); ++i) {
    const auto& t = model_->templates[ms[i].template_id];
    EXPECT_NEAR(dtt::Matcher::scoreAt(t.levels[0], pyr->levels[0], ms[i].x, ms[i].y), ms[i].score, 1e-3)
        << "match " << i;
  }
}

}  // namespace
