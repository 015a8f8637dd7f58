// Mesh and camera files: good files load, bad ones give errors that name the file.
#include "render_test_util.hpp"

#include "dtt/camera_io.hpp"
#include "dtt/mesh.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

using dtt::test::TempDir;

void writeText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

template <class E, class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

TEST(MeshIo, PlyWithColoursKeepsThem) {
  TempDir dir;
  dtt::Mesh box;
  dtt::test::addBox(box, {-10, -20, -30}, {10, 20, 30}, [](int f) { return cv::Vec3f(f == 0 ? 1.f : 0.f, 0.5f, 0.f); });
  dtt::test::writePly(box, dir.file("box.ply"));
  const dtt::Mesh m = dtt::loadMesh(dir.file("box.ply"));
  EXPECT_EQ(m.triangles(), 12u);
  ASSERT_TRUE(m.hasColours());
  ASSERT_EQ(m.colours.size(), m.vertices.size());
  bool red = false;
  for (const auto& c : m.colours) red |= c[0] > 0.99f && std::fabs(c[1] - 0.5f) < 0.01f;
  EXPECT_TRUE(red);
  EXPECT_NEAR(m.radius(), std::sqrt(100.0 + 400 + 900), 1e-3);
}

TEST(MeshIo, ObjWithoutColoursGetsNormals) {
  TempDir dir;
  const dtt::Mesh s = dtt::test::sphereMesh(25, 2);
  dtt::test::writeObj(s, dir.file("sphere.obj"));
  const dtt::Mesh m = dtt::loadMesh(dir.file("sphere.obj"));
  EXPECT_FALSE(m.hasColours());
  EXPECT_EQ(m.triangles(), s.triangles());
  ASSERT_EQ(m.normals.size(), m.vertices.size());
  // Generated smooth normals of a sphere point outwards (up to the winding).
  double agree = 0;
  for (size_t i = 0; i < m.vertices.size(); ++i)
    agree += std::fabs(m.normals[i].dot(m.vertices[i] / cv::norm(m.vertices[i])));
  EXPECT_GT(agree / m.vertices.size(), 0.95);
}

TEST(MeshIo, StlLoads) {
  TempDir dir;
  writeText(dir.file("tri.stl"),
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\nendfacet\n"
            "endsolid t\n");
  const dtt::Mesh m = dtt::loadMesh(dir.file("tri.stl"));
  EXPECT_EQ(m.triangles(), 1u);
}

TEST(MeshIo, MissingFileIsNamed) {
  const std::string e = errorOf<dtt::MeshError>([] { dtt::loadMesh("/nonexistent/dir/obj.ply"); });
  EXPECT_NE(e.find("/nonexistent/dir/obj.ply"), std::string::npos) << e;
  EXPECT_NE(e.find("no such"), std::string::npos) << e;
}

TEST(MeshIo, CorruptFileIsNamed) {
  TempDir dir;
  const std::string path = dir.file("broken.ply");
  writeText(path, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n");
  const std::string e = errorOf<dtt::MeshError>([&] { dtt::loadMesh(path); });
  ASSERT_FALSE(e.empty());
  EXPECT_NE(e.find(path), std::string::npos) << e;
  const std::string junk = dir.file("junk.obj");
  writeText(junk, "this is not a mesh\n");
  const std::string e2 = errorOf<dtt::MeshError>([&] { dtt::loadMesh(junk); });
  ASSERT_FALSE(e2.empty());
  EXPECT_NE(e2.find(junk), std::string::npos) << e2;
}

TEST(CameraIo, BopCameraJson) {
  const dtt::Camera c = dtt::parseCamera(
      R"({"cx": 325.26, "cy": 242.05, "depth_scale": 1.0, "fx": 572.41, "fy": 573.57, "height": 480, "width": 640})",
      "camera.json");
  EXPECT_TRUE(c.valid);
  EXPECT_DOUBLE_EQ(c.fx, 572.41);
  EXPECT_DOUBLE_EQ(c.cy, 242.05);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
}

TEST(CameraIo, SceneCameraAndCamK) {
  const dtt::Camera c = dtt::parseCamera(R"({"3": {"cam_K": [500, 0, 320, 0, 510, 240, 0, 0, 1], "depth_scale": 1}})",
                                         "scene_camera.json");
  EXPECT_DOUBLE_EQ(c.fx, 500);
  EXPECT_DOUBLE_EQ(c.fy, 510);
  EXPECT_DOUBLE_EQ(c.cx, 320);
  EXPECT_DOUBLE_EQ(c.cy, 240);
  EXPECT_EQ(c.width, 0);
}

TEST(CameraIo, ErrorsNameFileAndField) {
  EXPECT_NE(errorOf<dtt::CameraError>([] { dtt::parseCamera(R"({"fx": 1, "fy": 1, "cx": 2})", "cam.json"); })
                .find("cam.json: missing \"cy\""),
            std::string::npos);
  EXPECT_NE(errorOf<dtt::CameraError>([] { dtt::parseCamera("{\"fx\": ", "cam.json"); }).find("cam.json: not valid JSON"),
            std::string::npos);
  EXPECT_NE(errorOf<dtt::CameraError>([] { dtt::parseCamera(R"({"fx": -1, "fy": 1, "cx": 2, "cy": 2})", "c.json"); })
                .find("positive"),
            std::string::npos);
  EXPECT_NE(errorOf<dtt::CameraError>([] { dtt::loadCamera("/nonexistent/camera.json"); }).find("/nonexistent/camera.json"),
            std::string::npos);
}

}  // namespace
