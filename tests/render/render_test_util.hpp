// Helpers for the render tests: meshes generated in the test and written to a temporary folder.
#pragma once

#include "dtt/mesh.hpp"
#include "dtt/types.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <opencv2/core.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace dtt::test {

// A fresh temporary folder, removed when the object goes away.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "dtt-render-XXXXXX").string();
    path = ::mkdtemp(tmpl.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// Geodesic sphere of `radius` around `centre`, with outward normals.
inline Mesh sphereMesh(double radius, int subdivisions, cv::Vec3f centre = {0, 0, 0}) {
  const double p = (1 + std::sqrt(5.0)) / 2;
  std::vector<cv::Vec3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                              {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (auto& x : v) x /= cv::norm(x);
  std::vector<cv::Vec3i> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                              {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                              {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::vector<cv::Vec3i> g;
    for (const auto& t : f) {
      auto mid = [&](int a, int b) { v.push_back((v[a] + v[b]) / cv::norm(v[a] + v[b])); return int(v.size()) - 1; };
      const int a = mid(t[0], t[1]), b = mid(t[1], t[2]), c = mid(t[2], t[0]);
      g.push_back({t[0], a, c}); g.push_back({t[1], b, a}); g.push_back({t[2], c, b}); g.push_back({a, b, c});
    }
    f.swap(g);
  }
  Mesh m;
  for (const auto& x : v) {
    m.vertices.push_back(cv::Vec3f(x * radius) + centre);
    m.normals.push_back(cv::Vec3f(x));
  }
  for (const auto& t : f)
    for (int k = 0; k < 3; ++k) m.indices.push_back(static_cast<uint32_t>(t[k]));
  return m;
}

// Axis-aligned box [lo, hi] with one colour per face (flat: 4 own vertices per face).
inline void addBox(Mesh& m, cv::Vec3f lo, cv::Vec3f hi, const std::function<cv::Vec3f(int face)>& colour) {
  const cv::Vec3f n[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int fi = 0; fi < 6; ++fi) {
    const int a = fi / 2;                       // axis of the normal
    const int b = (a + 1) % 3, c = (a + 2) % 3;  // the face's own axes
    const float fixed = n[fi][a] > 0 ? hi[a] : lo[a];
    const uint32_t base = static_cast<uint32_t>(m.vertices.size());
    for (int k = 0; k < 4; ++k) {
      cv::Vec3f p;
      p[a] = fixed;
      p[b] = (k == 1 || k == 2) ? hi[b] : lo[b];
      p[c] = (k >= 2) ? hi[c] : lo[c];
      m.vertices.push_back(p);
      m.normals.push_back(n[fi]);
      m.colours.push_back(colour(fi));
    }
    for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
  }
}

// ASCII PLY with normals and, when the mesh has them, 8-bit vertex colours.
inline void writePly(const Mesh& m, const std::string& path) {
  std::ofstream o(path);
  o << "ply\nformat ascii 1.0\nelement vertex " << m.vertices.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n";
  if (m.hasColours()) o << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  o << "element face " << m.triangles() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    o << m.vertices[i][0] << ' ' << m.vertices[i][1] << ' ' << m.vertices[i][2] << ' ' << m.normals[i][0] << ' '
      << m.normals[i][1] << ' ' << m.normals[i][2];
    if (m.hasColours())
      for (int c = 0; c < 3; ++c) o << ' ' << static_cast<int>(std::lround(m.colours[i][c] * 255));
    o << '\n';
  }
  for (size_t t = 0; t < m.triangles(); ++t)
    o << "3 " << m.indices[3 * t] << ' ' << m.indices[3 * t + 1] << ' ' << m.indices[3 * t + 2] << '\n';
}

// Wavefront OBJ (positions and triangles only).
inline void writeObj(const Mesh& m, const std::string& path) {
  std::ofstream o(path);
  for (const auto& v : m.vertices) o << "v " << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
  for (size_t t = 0; t < m.triangles(); ++t)
    o << "f " << m.indices[3 * t] + 1 << ' ' << m.indices[3 * t + 1] + 1 << ' ' << m.indices[3 * t + 2] + 1 << '\n';
}

inline dtt::Camera kinect() {
  dtt::Camera c;
  c.valid = true;
  c.fx = 572.4;
  c.fy = 573.6;
  c.cx = 325.3;
  c.cy = 242.0;
  c.width = 640;
  c.height = 480;
  return c;
}

// An asymmetric object of coloured boxes (a base, a post at one corner, an arm), about 110 mm wide.
inline dtt::Mesh asymmetricObject() {
  dtt::Mesh m;
  dtt::test::addBox(m, {-45, -30, -25}, {45, 30, -5}, [](int f) { return f < 2 ? cv::Vec3f(0.9f, 0.2f, 0.1f) : cv::Vec3f(0.8f, 0.6f, 0.1f); });
  dtt::test::addBox(m, {20, 5, -5}, {40, 25, 55}, [](int f) { return f % 2 ? cv::Vec3f(0.1f, 0.3f, 0.9f) : cv::Vec3f(0.2f, 0.8f, 0.3f); });
  dtt::test::addBox(m, {-40, -25, -5}, {10, -12, 10}, [](int) { return cv::Vec3f(0.9f, 0.9f, 0.9f); });
  return m;
}

inline cv::Matx33d axisAngle(cv::Vec3d axis, double deg) {
  cv::Mat R;
  cv::Rodrigues(cv::Mat(axis / cv::norm(axis) * (deg * M_PI / 180)), R);
  return cv::Matx33d(R);
}

// Busy background: noise plus random coloured shapes.
inline cv::Mat clutter(cv::Size size, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat bg(size, CV_8UC3);
  rng.fill(bg, cv::RNG::UNIFORM, 40, 160);
  cv::GaussianBlur(bg, bg, cv::Size(0, 0), 2.0);
  for (int i = 0; i < 60; ++i) {
    const cv::Scalar col(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
    const cv::Point p(rng.uniform(0, size.width), rng.uniform(0, size.height));
    if (i % 2) cv::circle(bg, p, rng.uniform(5, 40), col, cv::FILLED, cv::LINE_AA);
    else cv::rectangle(bg, cv::Rect(p, cv::Size(rng.uniform(5, 80), rng.uniform(5, 80))), col, cv::FILLED);
  }
  return bg;
}

inline std::string dataRoot() {
  const char* e = std::getenv("DTT_DATA");
  return e && *e ? e : DTT_DATA_DEFAULT;
}

}  // namespace dtt::test
