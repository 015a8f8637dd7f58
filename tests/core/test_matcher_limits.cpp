// Limits cv::linemod has and we must not: odd image sizes, objects at the border, no wrap
// round the left/right border, more than 63 features, 1 to 4 pyramid levels.
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <functional>
#include <memory>

namespace {

constexpr float kArrow = 60;

std::shared_ptr<dtt::Model> uprightArrow(const dtt::Params& params = dtt::Params()) {
  return std::make_shared<dtt::Model>(dtt::test::arrowModel(kArrow, {0, 0, 1}, {1, 1, 1}, params));
}

const dtt::Match* bestOverlapping(const std::vector<dtt::Match>& ms, const cv::Rect& box, float min_iou) {
  const dtt::Match* best = nullptr;
  for (const auto& m : ms)
    if (dtt::iou(m.box, box) >= min_iou && (!best || m.score > best->score)) best = &m;
  return best;
}

// A large textured square (stripes, dots and blocks inside), so hundreds of distinct features exist.
cv::Rect drawTexture(cv::Mat& img, cv::Point origin, int side) {
  cv::RNG rng(2024);
  const cv::Rect r(origin, cv::Size(side, side));
  cv::rectangle(img, r, cv::Scalar(60, 70, 80), cv::FILLED);
  for (int i = 0; i < side * side / 500; ++i) {
    const cv::Point c = origin + cv::Point(rng.uniform(8, side - 8), rng.uniform(8, side - 8));
    const cv::Scalar col(rng.uniform(120, 250), rng.uniform(120, 250), rng.uniform(120, 250));
    switch (i % 3) {
      case 0: cv::circle(img, c, rng.uniform(3, 8), col, cv::FILLED, cv::LINE_AA); break;
      case 1: {
        cv::Point d(rng.uniform(-12, 12), rng.uniform(-12, 12));
        cv::line(img, c - d, c + d, col, 2, cv::LINE_AA);
        break;
      }
      default: cv::rectangle(img, cv::Rect(c, cv::Size(rng.uniform(4, 10), rng.uniform(4, 10))) & r, col, cv::FILLED);
    }
  }
  return r;
}

struct TexturedModel {
  std::shared_ptr<dtt::Model> model;
  cv::Rect train_box;
};

TexturedModel texturedModel(int side, int num_features, const dtt::Params& params) {
  TexturedModel out;
  out.model = std::make_shared<dtt::Model>();
  out.model->params = params;
  const int obj = out.model->addObject("texture");
  cv::Mat img(side + 80, side + 80, CV_8UC3);
  cv::RNG(5).fill(img, cv::RNG::NORMAL, cv::Scalar::all(140), cv::Scalar::all(4));
  out.train_box = drawTexture(img, {40, 40}, side);
  cv::Mat mask = cv::Mat::zeros(img.size(), CV_8U);
  mask(out.train_box).setTo(255);
  dtt::TrainOptions opt;
  opt.features.num_features = num_features;
  dtt::trainFromImage(*out.model, obj, img, mask, opt);
  return out;
}

TEST(OddSizes, BuildAndMatchWithoutError) {
  auto model = uprightArrow();
  dtt::Matcher matcher(model);
  dtt::MatchOptions opt;
  opt.threshold = 60;
  for (cv::Size sz : {cv::Size(1, 1), cv::Size(7, 5), cv::Size(2, 1000), cv::Size(33, 1000),
                      cv::Size(641, 479), cv::Size(1283, 727), cv::Size(1000, 33), cv::Size(61, 61)}) {
    SCOPED_TRACE(std::to_string(sz.width) + "x" + std::to_string(sz.height));
    for (int channels : {1, 3}) {
      cv::Mat img = dtt::test::clutter(sz, 3, channels);
      cv::Rect placed;
      if (sz.width > 200 && sz.height > 200)
        placed = dtt::test::drawArrow(img, {sz.width * 0.5f + 0.3f, sz.height * 0.5f - 0.6f}, 0, 1, kArrow);
      std::shared_ptr<const dtt::FeaturePyramid> pyr;
      ASSERT_NO_THROW(pyr = dtt::buildPyramid(img, model->params));
      ASSERT_EQ(pyr->levels.size(), 2u);
      EXPECT_EQ(pyr->size(), sz);
      EXPECT_EQ(pyr->levels[1].size, cv::Size((sz.width + 1) / 2, (sz.height + 1) / 2));
      std::vector<dtt::Match> ms;
      ASSERT_NO_THROW(ms = matcher.match(*pyr, opt));
      for (const auto& m : ms) ASSERT_TRUE(dtt::test::insideImage(*model, m, sz)) << m.x << "," << m.y;
      if (placed.area() > 0) {
        const dtt::Match* m = bestOverlapping(ms, placed, 0.7f);
        ASSERT_NE(m, nullptr) << "arrow in the middle not found";
        EXPECT_GE(m->score, 90.0f);
      }
    }
  }
}

// The object at every offset from the bottom-right corner over a full coarse cell (16 px at
// level 0 for T=8 on level 1), in an image whose size is not a multiple of T. `draw` draws it
// with its box's bottom-right corner at the given point and returns the box.
int borderSweep(const std::shared_ptr<dtt::Model>& model,
                const std::function<cv::Rect(cv::Mat&, cv::Point)>& draw) {
  dtt::Matcher matcher(model);
  dtt::MatchOptions opt;
  opt.threshold = 70;
  // The geometry is under test, not the coarse gate: blur and pyrDown weaken the coarse score
  // within a few pixels of the border, which the automatic gate (85 here) does not forgive.
  opt.coarse_threshold = 60;
  const cv::Size size(643, 329);
  int missed = 0;
  for (int gap = 4; gap < 20; ++gap) {
    cv::Mat img = dtt::test::clutter(size, 40 + gap);
    const cv::Rect box = draw(img, cv::Point(size.width - gap, size.height - gap));
    EXPECT_EQ(box.br(), cv::Point(size.width - gap, size.height - gap));
    const auto ms = matcher.detect(img, opt);
    const dtt::Match* m = bestOverlapping(ms, box, 0.7f);
    if (!m || m->score < 85) {
      ++missed;
      ADD_FAILURE() << "object " << gap << " px from the right/bottom border: "
                    << (m ? "found only at score " + std::to_string(m->score) : std::string("not found"));
    }
  }
  return missed;
}

TEST(OddSizes, ObjectAtTheRightAndBottomBorderIsFound) {
  // The arrow: long straight edges, forgiving to shifts along them.
  const int arrow_missed = borderSweep(uprightArrow(), [](cv::Mat& img, cv::Point br) {
    cv::Mat probe = cv::Mat::zeros(img.size(), CV_8UC3);
    const cv::Rect at = dtt::test::drawArrow(probe, {100, 100}, 0, 1, kArrow);
    return dtt::test::drawArrow(img, {100.0f + br.x - at.br().x, 100.0f + br.y - at.br().y}, 0, 1, kArrow);
  });
  // A blob texture: every feature must land on its own spot.
  const TexturedModel tm = texturedModel(120, 100, dtt::Params());
  const int texture_missed = borderSweep(tm.model, [](cv::Mat& img, cv::Point br) {
    return drawTexture(img, br - cv::Point(120, 120), 120);
  });
  std::printf("border sweep: arrow missed %d of 16 placements, texture %d of 16\n", arrow_missed, texture_missed);
}

// The arrow split across the left/right border: cv::linemod's linearized memories read a
// template that runs off the right border from the next rows at the left border. Two layouts:
// a plain circular shift (delta 0), and the right part one coarse row (16 px) lower, which is
// exactly where a wrapped read on level 1 (T=8) would land.
TEST(Borders, NoMatchWrapsRoundTheImageBorder) {
  auto model = uprightArrow();
  dtt::Matcher matcher(model);
  dtt::MatchOptions opt;
  opt.threshold = 50;
  const cv::Size size(400, 200);
  cv::Mat whole = dtt::test::clutter(size, 77);
  const cv::Rect box = dtt::test::drawArrow(whole, {200, 100}, 0, 1, kArrow);
  // Control: unsplit, it is found.
  {
    const auto ms = matcher.detect(whole, opt);
    const dtt::Match* m = bestOverlapping(ms, box, 0.7f);
    ASSERT_NE(m, nullptr);
    EXPECT_GE(m->score, 90.0f);
  }
  const int half = size.width / 2;
  for (int delta : {0, 8, 16}) {
    SCOPED_TRACE("right part moved down " + std::to_string(delta) + " px");
    // Columns [half, W) of `whole` (the arrow's right part) go to [0, half), moved down by
    // delta; columns [0, half) (its left part) go to [half, W).
    cv::Mat split = dtt::test::clutter(size, 78);
    whole.colRange(0, half).copyTo(split.colRange(half, size.width));
    whole(cv::Rect(half, 0, half, size.height - delta)).copyTo(split(cv::Rect(0, delta, half, size.height - delta)));
    const auto ms = matcher.detect(split, opt);
    float best = 0;
    for (const auto& m : ms) {
      ASSERT_TRUE(dtt::test::insideImage(*model, m, size)) << "match at " << m.x << "," << m.y << " leaves the image";
      best = std::max(best, m.score);
    }
    std::printf("split arrow, right part %d px lower: best score %.1f of %zu matches\n", delta, best, ms.size());
    // Half the arrow is visible on either side; a full-score match would need the wrap.
    EXPECT_LT(best, 80.0f) << "a match scored " << best << ": it can only come from a wrapped read";
  }
}

TEST(ManyFeatures, TemplatesWith200And1000FeaturesScoreFull) {
  for (int nf : {200, 1000}) {
    SCOPED_TRACE(std::to_string(nf) + " features");
    const TexturedModel tm = texturedModel(300, nf, dtt::Params());
    ASSERT_EQ(tm.model->templates.size(), 1u);
    const auto& t = tm.model->templates[0];
    const size_t f0 = t.levels[0].features.size();
    std::printf("num_features %d: level 0 has %zu features, level 1 %zu\n", nf, f0, t.levels[1].features.size());
    EXPECT_LE(f0, static_cast<size_t>(nf));
    EXPECT_GE(f0, static_cast<size_t>(nf) * 7 / 10) << "far fewer features than asked for";
    ASSERT_GT(f0, 63u);
    cv::Mat scene = dtt::test::clutter(cv::Size(800, 600), 9);
    const cv::Rect box = drawTexture(scene, {257, 171}, 300);
    dtt::Matcher matcher(tm.model);
    dtt::MatchOptions opt;
    opt.threshold = 80;
    const auto ms = matcher.detect(scene, opt);
    ASSERT_FALSE(ms.empty()) << "not found";
    const auto& m = ms[0];
    EXPECT_GE(m.score, 97.0f);
    EXPECT_LE(m.score, 100.0f) << "score above 100%: accumulation overflowed?";
    EXPECT_LE(std::abs(m.box.x - box.x), 2);
    EXPECT_LE(std::abs(m.box.y - box.y), 2);
    EXPECT_EQ(m.box.size(), box.size());
  }
}

TEST(PyramidLevels, OneToFourLevelsFindTheSameObjectAtFullScore) {
  const std::vector<std::vector<int>> Ts = {{4}, {4, 8}, {4, 4, 8}, {4, 4, 4, 8}};
  std::vector<float> scores;
  for (const auto& T : Ts) {
    SCOPED_TRACE(std::to_string(T.size()) + " levels");
    dtt::Params p;
    p.T = T;
    const TexturedModel tm = texturedModel(200, 150, p);
    ASSERT_EQ(tm.model->templates.size(), 1u);
    ASSERT_EQ(tm.model->templates[0].levels.size(), T.size());
    cv::Mat scene = dtt::test::clutter(cv::Size(640, 480), 31);
    const cv::Rect box = drawTexture(scene, {133, 97}, 200);  // odd offset: not aligned to 2^levels
    dtt::Matcher matcher(tm.model);
    dtt::MatchOptions opt;
    opt.threshold = 80;
    auto pyr = dtt::buildPyramid(scene, p);
    ASSERT_EQ(pyr->levels.size(), T.size());
    const auto ms = matcher.match(*pyr, opt);
    ASSERT_FALSE(ms.empty()) << "not found";
    EXPECT_GE(ms[0].score, 95.0f);
    EXPECT_LE(ms[0].score, 100.0f);
    // Within T/2 of level 0: a perfect copy scores 100% over a TxT plateau of positions.
    const int tol = 2;
    EXPECT_LE(std::abs(ms[0].box.x - box.x), tol);
    EXPECT_LE(std::abs(ms[0].box.y - box.y), tol);
    scores.push_back(ms[0].score);
    std::printf("%zu levels: best score %.2f at %d,%d (object at %d,%d)\n", T.size(), ms[0].score,
                ms[0].box.x, ms[0].box.y, box.x, box.y);
  }
  for (float s : scores) EXPECT_NEAR(s, scores[0], 3.0f) << "score scale differs between level counts";
}

}  // namespace
