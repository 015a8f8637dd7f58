// Learning from a mesh: posed templates, and detections on rendered scenes that give back the pose.
#include "render_test_util.hpp"

#include "dtt/matcher.hpp"
#include "dtt/mesh_train.hpp"
#include "dtt/nms.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <memory>

namespace {

double angleDeg(const cv::Matx33d& a, const cv::Matx33d& b) {
  const cv::Matx33d d = a.t() * b;
  return std::acos(std::max(-1.0, std::min(1.0, (cv::trace(d) - 1) / 2))) * 180 / M_PI;
}

using dtt::test::asymmetricObject;
using dtt::test::axisAngle;
using dtt::test::clutter;
using dtt::test::kinect;

struct Trained {
  std::shared_ptr<dtt::Model> model;
  dtt::ViewSampling sampling;
  std::vector<dtt::ViewPose> views;
  dtt::MeshTrainStats stats;
};

const Trained& trained() {
  static const Trained t = [] {
    Trained r;
    r.model = std::make_shared<dtt::Model>();
    const int id = r.model->addObject("blocks", "generated");
    r.sampling.subdivisions = 2;
    r.sampling.inplane = {-20, 20, 10};
    r.sampling.distances = {500};
    r.views = dtt::sampleViews(r.sampling);
    dtt::FeatureParams fp;
    r.stats = dtt::trainFromMesh(*r.model, id, asymmetricObject(), kinect(), r.sampling, fp);
    return r;
  }();
  return t;
}

TEST(MeshTrain, EveryViewGivesAPosedTemplate) {
  const Trained& t = trained();
  EXPECT_EQ(t.stats.views, static_cast<int>(t.views.size()));
  EXPECT_GT(t.stats.kept, t.stats.views * 9 / 10);
  EXPECT_EQ(t.stats.kept + t.stats.rejected_weak, t.stats.views);
  ASSERT_TRUE(t.model->camera.valid);
  EXPECT_DOUBLE_EQ(t.model->camera.fx, kinect().fx);
  for (const dtt::Template& tpl : t.model->templates) {
    ASSERT_TRUE(tpl.pose.valid);
    EXPECT_EQ(tpl.object_id, 0);
    EXPECT_NEAR(tpl.pose.t[2], 500, 1e-9);
    EXPECT_NEAR(cv::determinant(tpl.pose.R), 1.0, 1e-9);
    // The object origin lies inside the object's box for this compact object.
    EXPECT_TRUE(cv::Rect2f(tpl.box).contains(tpl.anchor)) << tpl.anchor << " " << tpl.box;
  }
}

TEST(MeshTrain, RejectsAnotherCameraAndDistancesInsideTheObject) {
  dtt::Model m = *trained().model;
  dtt::Camera other = kinect();
  other.fx = 600;
  dtt::ViewSampling s;
  s.subdivisions = 0;
  EXPECT_THROW(dtt::trainFromMesh(m, 0, asymmetricObject(), other, s, {}), std::invalid_argument);
  s.distances = {20};
  EXPECT_THROW(dtt::trainFromMesh(m, 0, asymmetricObject(), kinect(), s, {}), std::invalid_argument);
}

TEST(MeshTrain, DetectionOnARenderedSceneGivesBackThePose) {
  const Trained& t = trained();
  const dtt::Mesh mesh = asymmetricObject();
  const dtt::Matcher matcher(t.model);
  dtt::Renderer renderer;
  // Sampling step: neighbouring sphere points are <= ~16 deg apart, in-plane steps 10 deg.
  const double step_deg = 16.0;
  int tested = 0;
  for (size_t pick : {t.views.size() / 7, t.views.size() / 3, t.views.size() / 2, t.views.size() * 4 / 5}) {
    const dtt::ViewPose& v = t.views[pick];
    // A pose off the samples: a few degrees of extra rotation, off-centre, a little further away.
    dtt::Pose truth;
    truth.valid = true;
    truth.R = axisAngle({0.3, 1, 0.2}, 4.0) * v.pose.R;
    truth.t = cv::Vec3d(45, -30, 510);
    const dtt::RenderedView r = renderer.render(mesh, truth, kinect());
    cv::Mat scene = clutter(r.colour.size(), 11 + pick);
    r.colour.copyTo(scene, r.mask);
    dtt::MatchOptions opt;
    opt.threshold = 70;
    const auto matches = dtt::nms(matcher.detect(scene, opt), {0.3f, dtt::NmsMode::AcrossObjects});
    ASSERT_FALSE(matches.empty()) << "view " << pick;
    const dtt::Match& best = matches.front();
    const cv::Rect truth_box = cv::boundingRect(r.mask);
    const double inter = (best.box & truth_box).area();
    EXPECT_GT(inter / (best.box.area() + truth_box.area() - inter), 0.6) << "view " << pick;
    const dtt::Pose est = dtt::estimatePose(*t.model, best);
    ASSERT_TRUE(est.valid);
    EXPECT_LE(angleDeg(est.R, truth.R), step_deg) << "view " << pick << " elevation " << v.elevation;
    EXPECT_LT(cv::norm(est.t - truth.t) / cv::norm(truth.t), 0.04) << est.t << " vs " << truth.t;
    ++tested;
  }
  EXPECT_EQ(tested, 4);
}

}  // namespace
