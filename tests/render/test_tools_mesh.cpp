// dtt-train --mesh and dtt-detect --camera end to end, through the built programs.
#include "render_test_util.hpp"

#include "dtt/model.hpp"
#include "dtt/render.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <fstream>

namespace {

const std::string kTrain = std::string(DTT_BUILD_ROOT) + "/tools/dtt-train/dtt-train";
const std::string kDetect = std::string(DTT_BUILD_ROOT) + "/tools/dtt-detect/dtt-detect";

struct Result {
  int rc = -1;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& cmd) {
  Result r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = ::pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

dtt::Mesh blocks() {
  dtt::Mesh m;
  dtt::test::addBox(m, {-45, -30, -25}, {45, 30, -5}, [](int f) { return f < 2 ? cv::Vec3f(0.9f, 0.2f, 0.1f) : cv::Vec3f(0.8f, 0.6f, 0.1f); });
  dtt::test::addBox(m, {20, 5, -5}, {40, 25, 55}, [](int f) { return f % 2 ? cv::Vec3f(0.1f, 0.3f, 0.9f) : cv::Vec3f(0.2f, 0.8f, 0.3f); });
  return m;
}

TEST(MeshTools, TrainFromMeshesAndDetectWithPoses) {
  dtt::test::TempDir dir;
  dtt::test::writePly(blocks(), dir.file("blocks.ply"));
  dtt::test::writeObj(dtt::test::sphereMesh(40, 2), dir.file("ball.obj"));
  std::ofstream(dir.file("camera.json")) << R"({"fx": 572.4, "fy": 573.6, "cx": 325.3, "cy": 242.0, "width": 640, "height": 480})";
  const std::string model = dir.file("m.dttm");
  const std::string common = " --camera " + dir.file("camera.json") + " --output " + model +
                             " --subdivisions 1 --elevation 0:90 --inplane -10:10:10 --distances 450,550";
  Result a = run(kTrain + " --mesh " + dir.file("blocks.ply") + " --name blocks" + common);
  ASSERT_EQ(a.rc, 0) << a.out;
  EXPECT_NE(a.out.find("templates kept"), std::string::npos) << a.out;
  Result b = run(kTrain + " --mesh " + dir.file("ball.obj") + " --name ball" + common);
  ASSERT_EQ(b.rc, 0) << b.out;
  EXPECT_NE(b.out.find("adding to"), std::string::npos) << b.out;
  const dtt::Model m = dtt::loadModel(model);
  ASSERT_EQ(m.objects.size(), 2u);
  EXPECT_TRUE(m.camera.valid);
  EXPECT_NEAR(m.camera.fx, 572.4, 1e-9);
  EXPECT_GT(m.templateCount(0), 50);
  EXPECT_GT(m.templateCount(1), 50);
  for (const dtt::Template& t : m.templates) EXPECT_TRUE(t.pose.valid);

  // A rendered scene of the blocks at a sampled-like pose; dtt-detect reports its pose.
  dtt::Renderer r;
  dtt::Camera cam = m.camera;
  cam.width = 640;
  cam.height = 480;
  dtt::Pose truth = m.templates[m.templateCount(0) / 2].pose;
  truth.t = cv::Vec3d(-40, 20, truth.t[2]);
  const dtt::RenderedView v = r.render(blocks(), truth, cam);
  cv::Mat scene(480, 640, CV_8UC3, cv::Scalar(90, 110, 100));
  v.colour.copyTo(scene, v.mask);
  cv::imwrite(dir.file("scene.png"), scene);
  Result d = run(kDetect + " --model " + model + " --camera " + dir.file("camera.json") + " --threshold 80 " +
                 dir.file("scene.png") + " 2>/dev/null");
  ASSERT_EQ(d.rc, 0) << d.out;
  const nlohmann::json line = nlohmann::json::parse(d.out);
  ASSERT_FALSE(line["detections"].empty()) << d.out;
  const auto& best = line["detections"][0];
  EXPECT_EQ(best["object"], "blocks");
  ASSERT_TRUE(best.contains("pose")) << best.dump();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(best["pose"]["t"][i].get<double>(), truth.t[i], 0.05 * cv::norm(truth.t)) << i;

  // A wrong camera file is named in the error.
  Result bad = run(kDetect + " --model " + model + " --camera " + dir.file("nope.json") + " " + dir.file("scene.png"));
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.out.find("nope.json"), std::string::npos) << bad.out;
}

TEST(MeshTools, MissingOrBrokenMeshIsReported) {
  dtt::test::TempDir dir;
  std::ofstream(dir.file("camera.json")) << R"({"fx": 500, "fy": 500, "cx": 320, "cy": 240})";
  Result a = run(kTrain + " --mesh " + dir.file("missing.ply") + " --camera " + dir.file("camera.json") +
                 " --name x --output " + dir.file("m.dttm"));
  EXPECT_EQ(a.rc, 1) << a.out;
  EXPECT_NE(a.out.find(dir.file("missing.ply")), std::string::npos) << a.out;
  std::ofstream(dir.file("bad.ply")) << "ply\nformat ascii 1.0\nelement vertex 2\nend_header\n";
  Result b = run(kTrain + " --mesh " + dir.file("bad.ply") + " --camera " + dir.file("camera.json") +
                 " --name x --output " + dir.file("m.dttm"));
  EXPECT_EQ(b.rc, 1) << b.out;
  EXPECT_NE(b.out.find(dir.file("bad.ply")), std::string::npos) << b.out;
  Result c = run(kTrain + " --mesh " + dir.file("bad.ply") + " --name x --output " + dir.file("m.dttm"));
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find("--camera"), std::string::npos) << c.out;
  Result e = run(kTrain + " --mesh " + dir.file("bad.ply") + " --camera " + dir.file("camera.json") +
                 " --distances 400,-1 --name x --output " + dir.file("m.dttm"));
  EXPECT_EQ(e.rc, 2) << e.out;
}

}  // namespace
