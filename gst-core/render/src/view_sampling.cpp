#include "dtt/view_sampling.hpp"

#include <cmath>
#include <map>
#include <sstream>

namespace dtt {
namespace {

constexpr double kDeg = M_PI / 180.0;

cv::Vec3d unit(const cv::Vec3d& v) { return v / cv::norm(v); }

}  // namespace

std::string ViewSampling::validate() const {
  std::ostringstream e;
  if (subdivisions < 0 || subdivisions > 6) e << "icosahedron subdivisions must be 0..6 (got " << subdivisions << "). ";
  if (!(elevation_min >= -90 && elevation_max <= 90 && elevation_min <= elevation_max))
    e << "elevation must be MIN:MAX within -90..90 with MIN <= MAX. ";
  if (!(azimuth_min <= azimuth_max) || !std::isfinite(azimuth_min) || !std::isfinite(azimuth_max))
    e << "azimuth must be MIN:MAX with MIN <= MAX. ";
  if (!(inplane.step > 0) || inplane.max < inplane.min) e << "in-plane rotations must be MIN:MAX:STEP with STEP > 0. ";
  if (distances.empty()) e << "give at least one distance. ";
  for (double d : distances)
    if (!(d > 0) || !std::isfinite(d)) { e << "distances must be positive. "; break; }
  std::string s = e.str();
  if (!s.empty()) s.pop_back();
  return s;
}

std::vector<cv::Vec3d> icosphere(int subdivisions) {
  const double p = (1 + std::sqrt(5.0)) / 2;
  std::vector<cv::Vec3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                              {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (auto& x : v) x = unit(x);
  std::vector<cv::Vec3i> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                              {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                              {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(unit(v[a] + v[b]));
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<cv::Vec3i> g;
    g.reserve(f.size() * 4);
    for (const cv::Vec3i& t : f) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      g.push_back({t[0], a, c});
      g.push_back({t[1], b, a});
      g.push_back({t[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  return v;
}

cv::Matx33d lookAtRotation(double elevation, double azimuth, double inplane) {
  const double el = elevation * kDeg, az = azimuth * kDeg;
  const cv::Vec3d eye(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  const cv::Vec3d z = -eye;  // the camera looks at the origin
  cv::Vec3d up(0, 0, 1);
  cv::Vec3d up_img = up - up.dot(z) * z;
  // At a pole, take the limit of the nearby views at the same azimuth.
  if (cv::norm(up_img) < 1e-9) up_img = -cv::Vec3d(std::cos(az), std::sin(az), 0) * (elevation > 0 ? 1.0 : -1.0);
  const cv::Vec3d y = -unit(up_img);  // image y points down
  const cv::Vec3d x = y.cross(z);
  const cv::Matx33d R(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]);
  const double c = std::cos(inplane * kDeg), s = std::sin(inplane * kDeg);
  const cv::Matx33d Rz(c, -s, 0, s, c, 0, 0, 0, 1);
  return Rz * R;
}

std::vector<ViewPose> sampleViews(const ViewSampling& s) {
  const std::string err = s.validate();
  if (!err.empty()) throw std::invalid_argument(err);
  std::vector<ViewPose> out;
  const std::vector<float> rolls = s.inplane.values();
  const bool full_circle = s.azimuth_max - s.azimuth_min >= 360 - 1e-6;
  int viewpoint = 0;
  for (const cv::Vec3d& p : icosphere(s.subdivisions)) {
    const double el = std::asin(std::max(-1.0, std::min(1.0, p[2]))) / kDeg;
    double az = std::atan2(p[1], p[0]) / kDeg;
    if (az < 0) az += 360;
    if (el < s.elevation_min - 1e-6 || el > s.elevation_max + 1e-6) continue;
    if (!full_circle) {
      double a = az;
      while (a < s.azimuth_min - 1e-6) a += 360;
      while (a > s.azimuth_min + 360) a -= 360;
      if (a > s.azimuth_max + 1e-6) continue;
    }
    for (float roll : rolls)
      for (double d : s.distances) {
        ViewPose v;
        v.viewpoint = viewpoint;
        v.elevation = el;
        v.azimuth = az;
        v.inplane = roll;
        v.distance = d;
        v.pose.valid = true;
        v.pose.R = lookAtRotation(el, az, roll);
        v.pose.t = cv::Vec3d(0, 0, d);
        out.push_back(v);
      }
    ++viewpoint;
  }
  return out;
}

bool parseDistances(const std::string& s, std::vector<double>& out) {
  out.clear();
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, ',')) {
    try {
      size_t used = 0;
      const double d = std::stod(part, &used);
      if (used != part.size() || !(d > 0) || !std::isfinite(d)) return false;
      out.push_back(d);
    } catch (...) {
      return false;
    }
  }
  return !out.empty();
}

}  // namespace dtt
