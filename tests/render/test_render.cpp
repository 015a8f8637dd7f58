// Rendering: silhouette size, depth, image orientation and colours against analytic answers.
#include "render_test_util.hpp"

#include "dtt/camera_io.hpp"
#include "dtt/render.hpp"

#include <GL/osmesa.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <set>
#include <utility>

namespace {

dtt::Camera camera(int w = 640, int h = 480) {
  dtt::Camera c;
  c.valid = true;
  c.fx = c.fy = 600;
  c.cx = 319.5;
  c.cy = 239.5;
  c.width = w;
  c.height = h;
  return c;
}

dtt::Pose at(double x, double y, double z) {
  dtt::Pose p;
  p.valid = true;
  p.t = cv::Vec3d(x, y, z);
  return p;
}

TEST(Render, SphereAreaAndDepthMatchTheAnalyticProjection) {
  dtt::test::TempDir dir;
  dtt::test::writePly(dtt::test::sphereMesh(50, 4), dir.file("sphere.ply"));
  const dtt::Mesh mesh = dtt::loadMesh(dir.file("sphere.ply"));
  dtt::Renderer r;
  for (double d : {400.0, 800.0}) {
    const dtt::RenderedView v = r.render(mesh, at(0, 0, d), camera());
    ASSERT_EQ(v.colour.type(), CV_8UC3);
    ASSERT_EQ(v.depth.type(), CV_32F);
    // On the axis the silhouette is a circle of radius f r / sqrt(d^2 - r^2).
    const double rho = 600 * 50 / std::sqrt(d * d - 50 * 50);
    const double area = cv::countNonZero(v.mask);
    EXPECT_NEAR(area / (M_PI * rho * rho), 1.0, 0.02) << "distance " << d;
    const cv::Moments mo = cv::moments(v.mask, true);
    EXPECT_NEAR(mo.m10 / mo.m00, 319.5, 0.5);
    EXPECT_NEAR(mo.m01 / mo.m00, 239.5, 0.5);
    // The nearest point of the sphere, in front of its centre, is at d - r.
    EXPECT_NEAR(v.depth.at<float>(240, 320), d - 50, 1.0) << "distance " << d;
    double zmin = 1e9;
    for (int y = 0; y < v.depth.rows; ++y)
      for (int x = 0; x < v.depth.cols; ++x)
        if (v.mask.at<uint8_t>(y, x)) zmin = std::min(zmin, static_cast<double>(v.depth.at<float>(y, x)));
    EXPECT_NEAR(zmin, d - 50, 1.0);
    EXPECT_EQ(v.depth.at<float>(5, 5), 0.0f);
    EXPECT_EQ(v.mask.at<uint8_t>(5, 5), 0);
  }
}

TEST(Render, OffAxisObjectLandsWhereThePinholeModelSays) {
  const dtt::Mesh mesh = dtt::test::sphereMesh(20, 3);
  dtt::Renderer r;
  const dtt::RenderedView v = r.render(mesh, at(120, -80, 1000), camera());
  const cv::Moments mo = cv::moments(v.mask, true);
  ASSERT_GT(mo.m00, 0);
  // x right and y down, as in OpenCV (the sphere's image centroid sits within a pixel of the centre's projection).
  EXPECT_NEAR(mo.m10 / mo.m00, 319.5 + 600 * 120 / 1000.0, 1.0);
  EXPECT_NEAR(mo.m01 / mo.m00, 239.5 - 600 * 80 / 1000.0, 1.0);
}

TEST(Render, CubeFacesKeepTheirColoursAndPlace) {
  // With an identity rotation the camera looks down the model's +z: the -z face is nearest, head on.
  dtt::Mesh cube;
  dtt::test::addBox(cube, {-30, -30, -30}, {30, 30, 30}, [](int f) {
    return f == 5 ? cv::Vec3f(1, 0, 0) : cv::Vec3f(0, 0, 1);  // -z face red, others blue
  });
  dtt::Renderer r;
  const dtt::RenderedView v = r.render(cube, at(0, 0, 600), camera());
  // The near face spans +-30 at depth 570: a square of side 2 * 600 * 30 / 570 pixels.
  const cv::Rect bb = cv::boundingRect(v.mask);
  const double side = 2 * 600 * 30 / 570.0;
  EXPECT_NEAR(bb.width, side, 2.0);
  EXPECT_NEAR(bb.height, side, 2.0);
  EXPECT_NEAR(v.depth.at<float>(240, 320), 570.0, 1.0);
  const cv::Vec3b c = v.colour.at<cv::Vec3b>(240, 320);  // BGR
  EXPECT_GT(c[2], 200);
  EXPECT_LT(c[0], 30);
  EXPECT_LT(c[1], 30);

  // Two boxes: a left one (x < 0) green and a top one (y < 0) red show where they should.
  dtt::Mesh two;
  dtt::test::addBox(two, {-60, -10, -10}, {-40, 10, 10}, [](int) { return cv::Vec3f(0, 1, 0); });
  dtt::test::addBox(two, {-10, -60, -10}, {10, -40, 10}, [](int) { return cv::Vec3f(1, 0, 0); });
  const dtt::RenderedView w = r.render(two, at(0, 0, 600), camera());
  const cv::Vec3b left = w.colour.at<cv::Vec3b>(240, 320 - 50);
  const cv::Vec3b top = w.colour.at<cv::Vec3b>(240 - 50, 320);
  EXPECT_GT(left[1], 150);
  EXPECT_LT(left[2], 30);
  EXPECT_GT(top[2], 150);
  EXPECT_LT(top[1], 30);
  EXPECT_EQ(w.mask.at<uint8_t>(240 + 50, 320), 0);
  EXPECT_EQ(w.mask.at<uint8_t>(240, 320 + 50), 0);
}

TEST(Render, UncolouredMeshIsShadedGrey) {
  const dtt::Mesh mesh = dtt::test::sphereMesh(50, 3);
  dtt::Renderer r;
  const dtt::RenderedView v = r.render(mesh, at(0, 0, 500), camera());
  const cv::Vec3b centre = v.colour.at<cv::Vec3b>(240, 320);
  EXPECT_EQ(centre[0], centre[1]);
  EXPECT_EQ(centre[1], centre[2]);
  // Lambert with a headlight: the rim is darker than the centre facing the camera.
  const cv::Vec3b rim = v.colour.at<cv::Vec3b>(240, 320 + 58);
  ASSERT_EQ(v.mask.at<uint8_t>(240, 320 + 58), 255);
  EXPECT_LT(rim[0] + 20, centre[0]);
}

// A crop camera: the same intrinsics, the image cut at (x, y), w x h.
dtt::Camera crop(int x, int y, int w, int h) {
  dtt::Camera c = camera(w, h);
  c.cx -= x;
  c.cy -= y;
  return c;
}

void expectSameView(const dtt::RenderedView& a, const dtt::RenderedView& b, const std::string& what) {
  ASSERT_EQ(a.colour.size(), b.colour.size()) << what;
  EXPECT_EQ(cv::norm(a.colour, b.colour, cv::NORM_INF), 0) << what;
  // llvmpipe's depth interpolation depends a little on the framebuffer's size: 0.002 mm at 900.
  EXPECT_LT(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.01) << what;
  EXPECT_EQ(cv::norm(a.mask, b.mask, cv::NORM_INF), 0) << what;
}

// One renderer draws views of any size into a buffer that only grows: a small crop after a
// large view (nothing of the larger one left over) and a large view after small crops come out
// as a fresh renderer draws them.
TEST(Render, ViewsOfAnySizeMatchAFreshRenderersAfterOthers) {
  const dtt::Mesh mesh = dtt::test::sphereMesh(50, 3);
  dtt::Renderer reused;
  const dtt::Pose near = at(20, -10, 400), far = at(-30, 15, 900);
  const dtt::Camera small = crop(250, 170, 150, 110);
  const dtt::RenderedView small_alone = dtt::Renderer().render(mesh, far, small);
  const dtt::RenderedView large_alone = dtt::Renderer().render(mesh, near, camera());
  ASSERT_GT(cv::countNonZero(small_alone.mask), 100);
  expectSameView(reused.render(mesh, near, camera()), large_alone, "large first");
  expectSameView(reused.render(mesh, far, small), small_alone, "small after large");
  expectSameView(reused.render(mesh, near, camera()), large_alone, "large after small");
  expectSameView(reused.render(mesh, far, crop(0, 0, 700, 500)), dtt::Renderer().render(mesh, far, crop(0, 0, 700, 500)),
                 "larger than any before");
}

// OSMesa keeps a framebuffer for every size a context is made current with until the process
// ends: pose refinement renders crops of ever new sizes, which leaked about 0.3 MB a rendering.
// The renderer's buffer takes few sizes whatever the views' sizes.
TEST(Render, ManyViewSizesUseFewBufferSizes) {
  const dtt::Mesh mesh = dtt::test::sphereMesh(50, 2);
  dtt::Renderer r;
  std::set<std::pair<GLint, GLint>> sizes;
  for (int i = 0; i < 200; ++i) {
    const int w = 40 + (i * 37) % 600, h = 30 + (i * 53) % 450;
    r.render(mesh, at(0, 0, 600), crop(320 - w / 2, 240 - h / 2, w, h));
    GLint bw = 0, bh = 0, format = 0;
    void* buffer = nullptr;
    ASSERT_TRUE(OSMesaGetColorBuffer(OSMesaGetCurrentContext(), &bw, &bh, &format, &buffer));
    EXPECT_GE(bw, w);
    EXPECT_GE(bh, h);
    sizes.insert({bw, bh});
  }
  EXPECT_LE(sizes.size(), 8u) << "buffer sizes for 200 view sizes";
}

TEST(Render, BadArgumentsAreRejected) {
  const dtt::Mesh mesh = dtt::test::sphereMesh(50, 1);
  dtt::Renderer r;
  EXPECT_THROW(r.render(mesh, at(0, 0, -500), camera()), std::invalid_argument);
  dtt::Camera bad = camera();
  bad.width = 0;
  EXPECT_THROW(r.render(mesh, at(0, 0, 500), bad), std::invalid_argument);
  EXPECT_THROW(r.render(dtt::Mesh(), at(0, 0, 500), camera()), std::invalid_argument);
}

// The LM-O meshes rendered at their ground-truth poses cover the ground-truth boxes: checks
// units, axes, intrinsics and vertex colours on the real data.
TEST(Render, LmoMeshesAtGroundTruthPosesMatchBboxObj) {
  const std::string lmo = dtt::test::dataRoot() + "/lmo";
  const dtt::Camera cam = dtt::loadCamera(lmo + "/camera.json");  // throws (fails) when the data is missing
  std::ifstream gin(lmo + "/test/000002/scene_gt.json"), iin(lmo + "/test/000002/scene_gt_info.json");
  ASSERT_TRUE(gin && iin) << "missing LM-O ground truth under " << lmo;
  nlohmann::json gt, info;
  gin >> gt;
  iin >> info;
  const std::string image = gt.begin().key();
  dtt::Renderer r;
  int checked = 0;
  for (size_t k = 0; k < gt[image].size(); ++k) {
    const auto& g = gt[image][k];
    char name[64];
    std::snprintf(name, sizeof name, "/models/obj_%06d.ply", g["obj_id"].get<int>());
    const dtt::Mesh mesh = dtt::loadMesh(lmo + name);
    EXPECT_TRUE(mesh.hasColours()) << name;
    dtt::Pose p;
    p.valid = true;
    for (int i = 0; i < 9; ++i) p.R(i / 3, i % 3) = g["cam_R_m2c"][i].get<double>();
    for (int i = 0; i < 3; ++i) p.t[i] = g["cam_t_m2c"][i].get<double>();
    // Render larger than the frame so objects cut by the border keep their full box.
    dtt::Camera big = cam;
    big.width = cam.width + 400;
    big.height = cam.height + 400;
    big.cx += 200;
    big.cy += 200;
    const dtt::RenderedView v = r.render(mesh, p, big);
    cv::Rect bb = cv::boundingRect(v.mask);
    bb.x -= 200;
    bb.y -= 200;
    const auto& b = info[image][k]["bbox_obj"];
    const cv::Rect ref(b[0].get<int>(), b[1].get<int>(), b[2].get<int>(), b[3].get<int>());
    const double inter = (bb & ref).area(), uni = bb.area() + ref.area() - inter;
    EXPECT_GT(inter / uni, 0.9) << name << " rendered " << bb << " vs bbox_obj " << ref;
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

}  // namespace
