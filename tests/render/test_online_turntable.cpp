// Online learning from a synthetic turntable clip: a rendered mesh turning in front of the
// camera, learnt frame by frame (dtt/online.hpp) from its even frames and detected in the odd
// ones, which it never saw, pasted on clutter it never saw either.
#include "render_test_util.hpp"

#include "dtt/matcher.hpp"
#include "dtt/online.hpp"
#include "dtt/render.hpp"
#include "dtt/view_sampling.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

namespace {

constexpr int kFrames = 90;  // 4 degrees a frame: one full turn

struct Shot {
  cv::Mat image, mask;
  cv::Rect box;
};

// Frame `i`: the object seen from 30 degrees above, turned by 4 i degrees about its vertical axis,
// 500 mm away, on clutter that differs every frame.
Shot frame(dtt::Renderer& renderer, const dtt::Mesh& mesh, int i) {
  dtt::Pose pose;
  pose.valid = true;
  pose.R = dtt::lookAtRotation(30, 4.0 * i, 0);
  pose.t = cv::Vec3d(0, 0, 500);
  const dtt::RenderedView v = renderer.render(mesh, pose, dtt::test::kinect());
  Shot s;
  s.image = dtt::test::clutter(v.colour.size(), 1000 + i);
  v.colour.copyTo(s.image, v.mask);
  s.mask = v.mask;
  s.box = cv::boundingRect(v.mask);
  return s;
}

double iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  return inter / (a.area() + b.area() - inter);
}

TEST(OnlineTurntable, LearntFromEvenFramesDetectsTheOddOnes) {
  dtt::Renderer renderer;
  const dtt::Mesh mesh = dtt::test::asymmetricObject();
  dtt::OnlineLearner learner(dtt::Model(), "blocks", dtt::OnlineOptions());
  int kept = 0;
  for (int i = 0; i < kFrames; i += 2) {
    const Shot s = frame(renderer, mesh, i);
    ASSERT_GT(s.box.area(), 2000) << "frame " << i << ": the object must be in view";
    kept += learner.learn(s.image, s.mask, i).outcome == dtt::OnlineStep::Kept;
  }
  EXPECT_EQ(kept, learner.templates());
  EXPECT_GT(kept, 5);
  const dtt::Matcher matcher(std::make_shared<dtt::Model>(learner.model()));
  dtt::MatchOptions mo;
  mo.threshold = 80;
  int found = 0, tested = 0;
  for (int i = 1; i < kFrames; i += 2) {
    const Shot s = frame(renderer, mesh, i);
    const auto matches = matcher.detect(s.image, mo);
    ++tested;
    found += !matches.empty() && iou(matches[0].box, s.box) >= 0.5;
  }
  std::printf("turntable: %d templates from %d frames; %d of %d held-out frames found (best match IoU >= 0.5)\n",
              kept, kFrames / 2, found, tested);
  EXPECT_GE(found, tested * 9 / 10);
}

}  // namespace
