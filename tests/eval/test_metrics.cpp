// Metric primitives against hand-computed values.
#include "dtt/eval.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <cmath>

using namespace dtt::eval;

namespace {

// Scores 0.9 TP, 0.8 FP, 0.7 TP, 0.6 FP with 4 GT: points (0.25, 1), (0.25, 0.5), (0.5, 2/3), (0.5, 0.5).
std::vector<PrPoint> handCurve() {
  return prCurve({{0.7, true}, {0.9, true}, {0.6, false}, {0.8, false}}, 4);
}

}  // namespace

TEST(EvalMetrics, IouOfKnownBoxes) {
  EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {10, 0, 10, 10}), 0.0);
  EXPECT_DOUBLE_EQ(iou({0, 0, 0, 10}, {0, 0, 0, 10}), 0.0);  // empty boxes never overlap
}

TEST(EvalMetrics, PrCurveSortsByScore) {
  const auto pr = handCurve();
  ASSERT_EQ(pr.size(), 4u);
  EXPECT_DOUBLE_EQ(pr[0].threshold, 0.9);
  EXPECT_DOUBLE_EQ(pr[0].precision, 1.0);
  EXPECT_DOUBLE_EQ(pr[0].recall, 0.25);
  EXPECT_DOUBLE_EQ(pr[1].precision, 0.5);
  EXPECT_DOUBLE_EQ(pr[2].precision, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(pr[2].recall, 0.5);
  EXPECT_EQ(pr[3].tp, 2);
  EXPECT_EQ(pr[3].fp, 2);
}

TEST(EvalMetrics, TiedScoresEnterTogether) {
  const auto pr = prCurve({{0.5, true}, {0.5, false}, {0.4, true}}, 2);
  ASSERT_EQ(pr.size(), 2u);
  EXPECT_DOUBLE_EQ(pr[0].precision, 0.5);
  EXPECT_DOUBLE_EQ(pr[0].recall, 0.5);
}

TEST(EvalMetrics, AucOfHandComputedCurve) {
  // 0.25 * 1 (from recall 0 at the first precision) + 0 + 0.25 * (0.5 + 2/3) / 2 + 0
  EXPECT_NEAR(areaUnderCurve(handCurve()), 0.25 + 0.25 * (0.5 + 2.0 / 3.0) / 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(areaUnderCurve({}), 0.0);
}

TEST(EvalMetrics, AllPointInterpolatedAp) {
  // Interpolated precision: 1 up to recall 0.25, then 2/3 up to 0.5.
  EXPECT_NEAR(averagePrecision(handCurve()), 0.25 * 1.0 + 0.25 * 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(averagePrecision(prCurve({{1, true}, {0.9, true}}, 2)), 1.0);
  EXPECT_DOUBLE_EQ(averagePrecision(prCurve({}, 3)), 0.0);
}

TEST(EvalMetrics, PrecisionAtRecall) {
  const auto pr = handCurve();
  EXPECT_NEAR(precisionAtRecall(pr, 0.5), 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(precisionAtRecall(pr, 0.25), 1.0);
  EXPECT_DOUBLE_EQ(precisionAtRecall(pr, 0.7), 0.0);  // never reached
}

TEST(EvalMetrics, F1AlongTheCurve) {
  const auto pr = handCurve();
  EXPECT_NEAR(pr[0].f1, 2 * 1.0 * 0.25 / 1.25, 1e-12);
  EXPECT_NEAR(pr[2].f1, 2 * (2.0 / 3.0) * 0.5 / (2.0 / 3.0 + 0.5), 1e-12);
}

TEST(EvalMetrics, RotationErrorOfKnownRotation) {
  cv::Matx33d R_gt, delta;
  cv::Rodrigues(cv::Vec3d(0.2, -0.4, 0.9), R_gt);
  const cv::Vec3d axis = cv::normalize(cv::Vec3d(1, 1, 0));
  cv::Rodrigues(axis * (37.0 * CV_PI / 180.0), delta);
  EXPECT_NEAR(rotationErrorDeg(R_gt, R_gt * delta), 37.0, 1e-9);
  EXPECT_NEAR(rotationErrorDeg(R_gt, R_gt), 0.0, 1e-6);
  cv::Rodrigues(axis * CV_PI, delta);
  EXPECT_NEAR(rotationErrorDeg(R_gt, R_gt * delta), 180.0, 1e-6);
}
