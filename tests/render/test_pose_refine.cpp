// 6D pose refinement (issue 11): a rendered view of a real LM-O mesh at a known pose, started
// from a perturbed pose, comes back within a degree and 2 % of depth.
#include "dtt/camera_io.hpp"
#include "dtt/mesh.hpp"
#include "dtt/pose_refine.hpp"
#include "dtt/render.hpp"
#include "dtt/view_sampling.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <random>
#include <string>

namespace {

std::string dataDir() {
  const char* env = std::getenv("DTT_DATA");
  return env && *env ? std::string(env) : std::string(DTT_DATA_DEFAULT);
}

double angleDeg(const cv::Matx33d& A, const cv::Matx33d& B) {
  const cv::Matx33d D = A.t() * B;
  return std::acos(std::clamp((cv::trace(D) - 1) / 2, -1.0, 1.0)) * 180.0 / CV_PI;
}

struct Scene {
  dtt::Mesh mesh;
  dtt::Camera camera;
  cv::Mat gray;
  dtt::Pose truth;
};

// The mesh rendered at `truth` over a textured grey background, with noise.
Scene makeScene(const std::string& mesh_file, double elevation, double azimuth, double inplane, double distance) {
  Scene s;
  s.mesh = dtt::loadMesh(dataDir() + "/lmo/models/" + mesh_file);
  s.camera = dtt::loadCamera(dataDir() + "/lmo/camera.json");
  s.truth.valid = true;
  s.truth.R = dtt::lookAtRotation(elevation, azimuth, inplane);
  s.truth.t = cv::Vec3d(20, -15, distance);
  dtt::Renderer r;
  const dtt::RenderedView v = r.render(s.mesh, s.truth, s.camera);
  cv::Mat bg(v.colour.size(), CV_8UC3);
  cv::RNG rng(7);
  rng.fill(bg, cv::RNG::UNIFORM, 90, 150);
  cv::GaussianBlur(bg, bg, cv::Size(), 3);
  cv::Mat frame = bg.clone();
  v.colour.copyTo(frame, v.mask);
  cv::cvtColor(frame, s.gray, cv::COLOR_BGR2GRAY);
  cv::Mat noise(s.gray.size(), CV_16S);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  cv::Mat g16;
  s.gray.convertTo(g16, CV_16S);
  g16 += noise;
  g16.convertTo(s.gray, CV_8U);
  return s;
}

dtt::Pose perturb(const dtt::Pose& p, double deg, double depth_frac, double shift_mm, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0, 1);
  cv::Vec3d axis(N(rng), N(rng), N(rng));
  axis /= cv::norm(axis);
  cv::Matx33d dR;
  cv::Rodrigues(axis * (deg * CV_PI / 180.0), dR);
  dtt::Pose q = p;
  q.R = dR * p.R;
  q.t = p.t * (1 + depth_frac) + cv::Vec3d(shift_mm, -shift_mm, 0);
  return q;
}

}  // namespace

TEST(PoseRefine, RecoversAPerturbedRenderedPose) {
  struct Case { const char* mesh; double el, az, ip, dist; };
  const Case cases[] = {{"obj_000001.ply", 30, 40, 10, 700}, {"obj_000005.ply", 45, 200, -20, 800},
                        {"obj_000008.ply", 20, 120, 30, 750}};
  dtt::Renderer renderer;
  int seed = 1;
  for (const Case& c : cases) {
    const Scene s = makeScene(c.mesh, c.el, c.az, c.ip, c.dist);
    for (double deg : {5.0, 8.0}) {
      const dtt::Pose start = perturb(s.truth, deg, 0.03, 3, seed++);
      const dtt::PoseRefineResult r = dtt::refinePose(s.gray, s.mesh, s.camera, start, renderer);
      SCOPED_TRACE(std::string(c.mesh) + " perturbed by " + std::to_string(deg) + " deg");
      ASSERT_TRUE(r.ok);
      const double rot = angleDeg(r.pose.R, s.truth.R), depth = std::fabs(r.pose.t[2] / s.truth.t[2] - 1);
      EXPECT_LT(rot, 1.0) << "start " << angleDeg(start.R, s.truth.R) << " deg";
      EXPECT_LT(depth, 0.02);
      EXPECT_GT(r.fit, 0.7f);
    }
  }
}

TEST(PoseRefine, RefusesBadInput) {
  const Scene s = makeScene("obj_000001.ply", 30, 40, 10, 700);
  dtt::Renderer renderer;
  dtt::Pose start = s.truth;
  EXPECT_FALSE(dtt::refinePose(cv::Mat(), s.mesh, s.camera, start, renderer).ok);
  EXPECT_FALSE(dtt::refinePose(cv::Mat(100, 100, CV_8U, cv::Scalar(0)), s.mesh, s.camera, start, renderer).ok)
      << "frame size unlike the camera's";
  dtt::Pose behind = start;
  behind.t[2] = -700;
  EXPECT_FALSE(dtt::refinePose(s.gray, s.mesh, s.camera, behind, renderer).ok);
  dtt::Pose invalid;
  EXPECT_FALSE(dtt::refinePose(s.gray, s.mesh, s.camera, invalid, renderer).ok);
  const cv::Mat blank(s.gray.size(), CV_8U, cv::Scalar(128));
  const dtt::PoseRefineResult r = dtt::refinePose(blank, s.mesh, s.camera, start, renderer);
  EXPECT_FALSE(r.ok) << "no edges to fit";
}

TEST(PoseRefine, StartsAreTheDetectionAndItsSuppressedNeighbours) {
  dtt::Model model;
  model.camera = dtt::loadCamera(dataDir() + "/lmo/camera.json");
  const int a = model.addObject("a"), b = model.addObject("b");
  for (int i = 0; i < 4; ++i) {
    dtt::Template t;
    t.object_id = i < 3 ? a : b;
    t.pose.valid = true;
    t.pose.R = dtt::lookAtRotation(30, 20.0 * i, 0);
    t.pose.t = cv::Vec3d(0, 0, 600 + 10 * i);
    t.box = cv::Rect(0, 0, 60, 60);
    t.anchor = cv::Point2f(30, 30);
    model.addTemplate(t);
  }
  auto match = [&](int tid, int x, float score) {
    dtt::Match m;
    m.template_id = tid;
    m.object_id = model.templates[tid].object_id;
    m.x = x;
    m.y = 100;
    m.score = score;
    m.box = cv::Rect(x, 100, 60, 60);
    return m;
  };
  // Raw matches best first: the detection, a neighbour at the same place, one far away, one of
  // another object at the same place, and a second neighbour.
  const std::vector<dtt::Match> raw = {match(0, 200, 95), match(1, 203, 93), match(1, 400, 92), match(3, 200, 91),
                                       match(2, 198, 90)};
  const std::vector<dtt::Pose> starts = dtt::poseStarts(model, raw[0], raw, 5);
  ASSERT_EQ(starts.size(), 3u);
  EXPECT_LT(angleDeg(starts[0].R, dtt::estimatePose(model, raw[0]).R), 1e-9);
  EXPECT_LT(angleDeg(starts[1].R, dtt::estimatePose(model, raw[1]).R), 1e-9);
  EXPECT_LT(angleDeg(starts[2].R, dtt::estimatePose(model, raw[4]).R), 1e-9);
  EXPECT_EQ(dtt::poseStarts(model, raw[0], raw, 2).size(), 2u);
  // Templates 0, 1 and 2 are views 20 degrees apart: 25 degrees apart at least keeps 0 and 2.
  ASSERT_NEAR(angleDeg(starts[0].R, starts[1].R), 20, 1);
  const std::vector<dtt::Pose> apart = dtt::poseStarts(model, raw[0], raw, 5, nullptr, 25);
  ASSERT_EQ(apart.size(), 2u);
  EXPECT_LT(angleDeg(apart[1].R, dtt::estimatePose(model, raw[4]).R), 1e-9);
  dtt::Match unposed = raw[0];
  unposed.template_id = -1;
  EXPECT_TRUE(dtt::poseStarts(model, unposed, raw, 5).empty());
}
