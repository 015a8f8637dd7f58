// View sampling on the sphere: counts, coverage, and the look-at rotations.
#include "dtt/view_sampling.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

double angleDeg(const cv::Matx33d& a, const cv::Matx33d& b) {
  const cv::Matx33d d = a.t() * b;
  const double c = std::max(-1.0, std::min(1.0, (cv::trace(d) - 1) / 2));
  return std::acos(c) * 180 / M_PI;
}

TEST(ViewSampling, IcosphereCountsAndUnitLength) {
  const size_t expected[] = {12, 42, 162, 642};
  for (int s = 0; s < 4; ++s) {
    const auto v = dtt::icosphere(s);
    EXPECT_EQ(v.size(), expected[s]);
    for (const auto& p : v) EXPECT_NEAR(cv::norm(p), 1.0, 1e-9);
  }
  // Subdivision 2: every point has a neighbour within ~16 deg, and none closer than ~12 deg.
  const auto v = dtt::icosphere(2);
  for (size_t i = 0; i < v.size(); ++i) {
    double best = 180;
    for (size_t j = 0; j < v.size(); ++j)
      if (i != j) best = std::min(best, std::acos(std::min(1.0, v[i].dot(v[j]))) * 180 / M_PI);
    EXPECT_GT(best, 11.0);
    EXPECT_LT(best, 18.0);
  }
}

TEST(ViewSampling, LookAtPutsTheOriginOnTheAxisAndZUp) {
  for (double el : {0.0, 30.0, 60.0, 89.0})
    for (double az : {0.0, 45.0, 200.0}) {
      const cv::Matx33d R = dtt::lookAtRotation(el, az, 0);
      EXPECT_NEAR(cv::determinant(R), 1.0, 1e-9);
      EXPECT_LT(cv::norm(R * R.t() - cv::Matx33d::eye()), 1e-9);
      const double e = el * M_PI / 180, a = az * M_PI / 180;
      const cv::Vec3d eye = cv::Vec3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)) * 700.0;
      const cv::Vec3d t(0, 0, 700);
      // The camera centre is at `eye` in model coordinates: R * eye + t = 0.
      EXPECT_LT(cv::norm(R * eye + t), 1e-6);
      // The model's +z axis points up in the image (negative y) for all but the top view.
      if (el < 89) {
        EXPECT_LT((R * cv::Vec3d(0, 0, 1))[1], 0);
      }
    }
  // In-plane rotation is a roll about the optical axis by that angle.
  const cv::Matx33d R0 = dtt::lookAtRotation(40, 10, 0), R1 = dtt::lookAtRotation(40, 10, 25);
  EXPECT_NEAR(angleDeg(R0, R1), 25.0, 1e-6);
  EXPECT_LT(cv::norm(R0.row(2) - R1.row(2)), 1e-9);
  // Positive roll turns image content clockwise on screen (y down): +x moves towards +y.
  const cv::Vec3d x_img = R1 * R0.t() * cv::Vec3d(1, 0, 0);
  EXPECT_GT(x_img[1], 0);
}

TEST(ViewSampling, RangesFilterTheSphere) {
  dtt::ViewSampling s;
  s.subdivisions = 2;
  s.distances = {500, 800};
  s.inplane = {-10, 10, 10};
  const auto views = dtt::sampleViews(s);
  ASSERT_FALSE(views.empty());
  int points = 0;
  for (const auto& v : views) {
    EXPECT_GE(v.elevation, -1e-6);
    EXPECT_LE(v.elevation, 90 + 1e-6);
    points = std::max(points, v.viewpoint + 1);
    EXPECT_NEAR(v.pose.t[2], v.distance, 1e-9);
    EXPECT_TRUE(v.pose.valid);
  }
  EXPECT_EQ(views.size(), static_cast<size_t>(points) * 3 * 2);
  // The upper hemisphere (equator included) holds a little over half of the 162 points.
  EXPECT_GT(points, 81);
  EXPECT_LT(points, 110);

  s.azimuth_min = 0;
  s.azimuth_max = 90;
  s.elevation_min = 10;
  s.elevation_max = 50;
  for (const auto& v : dtt::sampleViews(s)) {
    EXPECT_LE(v.azimuth, 90 + 1e-6);
    EXPECT_GE(v.elevation, 10 - 1e-6);
    EXPECT_LE(v.elevation, 50 + 1e-6);
  }
}

TEST(ViewSampling, InvalidSettingsAreExplained) {
  dtt::ViewSampling s;
  s.distances.clear();
  EXPECT_NE(s.validate().find("distance"), std::string::npos);
  EXPECT_THROW(dtt::sampleViews(s), std::invalid_argument);
  s.distances = {500};
  s.elevation_min = 60;
  s.elevation_max = 10;
  EXPECT_NE(s.validate().find("elevation"), std::string::npos);
  std::vector<double> d;
  EXPECT_TRUE(dtt::parseDistances("400,600.5,1000", d));
  EXPECT_EQ(d.size(), 3u);
  EXPECT_FALSE(dtt::parseDistances("400,-3", d));
  EXPECT_FALSE(dtt::parseDistances("400,abc", d));
}

}  // namespace
