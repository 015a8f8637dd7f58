// Non-maximum suppression and IoU on hand-made cases.
#include "dtt/nms.hpp"

#include <gtest/gtest.h>

namespace {

dtt::Match det(int object, float score, cv::Rect box, int tid = 0) {
  dtt::Match m;
  m.object_id = object;
  m.score = score;
  m.box = box;
  m.x = box.x;
  m.y = box.y;
  m.template_id = tid;
  return m;
}

TEST(Iou, HandCases) {
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0f);
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0f / 150.0f);
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 10, 10}, {0, 0, 10, 20}), 0.5f);
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 10, 10}, {10, 0, 10, 10}), 0.0f) << "touching boxes do not overlap";
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 10, 10}, {50, 50, 5, 5}), 0.0f);
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 20, 20}, {5, 5, 10, 10}), 100.0f / 400.0f);
  EXPECT_FLOAT_EQ(dtt::iou({2, 3, 4, 5}, {0, 0, 1, 1}), dtt::iou({0, 0, 1, 1}, {2, 3, 4, 5}));
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 0, 0}, {0, 0, 0, 0}), 0.0f) << "empty boxes";
  EXPECT_FLOAT_EQ(dtt::iou({0, 0, 0, 0}, {0, 0, 10, 10}), 0.0f);
}

TEST(Nms, EmptyInput) {
  for (auto mode : {dtt::NmsMode::PerObject, dtt::NmsMode::AcrossObjects, dtt::NmsMode::LargestWins})
    EXPECT_TRUE(dtt::nms({}, {0.5f, mode}).empty());
}

TEST(Nms, PerObjectKeepsOverlappingDetectionsOfDifferentObjects) {
  const auto kept = dtt::nms({det(0, 90, {0, 0, 50, 50}), det(1, 80, {5, 5, 50, 50}),
                              det(0, 85, {3, 2, 50, 50}), det(1, 70, {6, 4, 50, 50})},
                             {0.5f, dtt::NmsMode::PerObject});
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].object_id, 0);
  EXPECT_EQ(kept[0].score, 90);
  EXPECT_EQ(kept[1].object_id, 1);
  EXPECT_EQ(kept[1].score, 80);
}

TEST(Nms, AcrossObjectsKeepsOnlyTheBest) {
  const auto kept = dtt::nms({det(1, 80, {5, 5, 50, 50}), det(0, 90, {0, 0, 50, 50}),
                              det(2, 95, {300, 300, 40, 40})},
                             {0.5f, dtt::NmsMode::AcrossObjects});
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].score, 95) << "best first";
  EXPECT_EQ(kept[1].object_id, 0);
}

TEST(Nms, LargestWinsKeepsTheBigBoxOverASmallerOneInsideIt) {
  // IoU of the two is only 0.16, yet the small one lies inside the big one.
  const auto kept = dtt::nms({det(0, 95, {20, 20, 40, 40}), det(1, 70, {0, 0, 100, 100}),
                              det(0, 60, {300, 0, 10, 10})},
                             {0.5f, dtt::NmsMode::LargestWins});
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].box, cv::Rect(0, 0, 100, 100)) << "the larger box must win despite its lower score";
  EXPECT_EQ(kept[1].box, cv::Rect(300, 0, 10, 10));
  // The same pair under IoU rules: both survive (IoU 0.16).
  EXPECT_EQ(dtt::nms({det(0, 95, {20, 20, 40, 40}), det(0, 70, {0, 0, 100, 100})}, {0.5f,
                     dtt::NmsMode::PerObject}).size(), 2u);
}

TEST(Nms, ThresholdEdges) {
  // IoU exactly 0.5: suppression needs more than the threshold.
  const std::vector<dtt::Match> pair = {det(0, 90, {0, 0, 10, 10}), det(0, 80, {0, 0, 10, 20})};
  EXPECT_EQ(dtt::nms(pair, {0.5f, dtt::NmsMode::PerObject}).size(), 2u);
  EXPECT_EQ(dtt::nms(pair, {0.49f, dtt::NmsMode::PerObject}).size(), 1u);
  // Threshold 0: any overlap suppresses, touching does not.
  EXPECT_EQ(dtt::nms({det(0, 90, {0, 0, 10, 10}), det(0, 80, {9, 9, 10, 10})}, {0.0f, dtt::NmsMode::PerObject}).size(), 1u);
  EXPECT_EQ(dtt::nms({det(0, 90, {0, 0, 10, 10}), det(0, 80, {10, 0, 10, 10})}, {0.0f, dtt::NmsMode::PerObject}).size(), 2u);
  // Threshold 1: nothing is suppressed, not even exact duplicates (IoU is never above 1).
  EXPECT_EQ(dtt::nms(pair, {1.0f, dtt::NmsMode::PerObject}).size(), 2u);
  // Equal scores: the lower template id wins, deterministically.
  const auto tie = dtt::nms({det(0, 80, {1, 0, 10, 10}, 7), det(0, 80, {0, 0, 10, 10}, 3)}, {0.3f,
                            dtt::NmsMode::PerObject});
  ASSERT_EQ(tie.size(), 1u);
  EXPECT_EQ(tie[0].template_id, 3);
}

TEST(Nms, ChainsSuppressOnlyAgainstKeptBoxes) {
  // A suppresses B, B would suppress C, but C does not overlap A enough: C survives.
  const auto kept = dtt::nms({det(0, 90, {0, 0, 10, 10}), det(0, 80, {4, 0, 10, 10}), det(0, 70, {8, 0, 10, 10})},
                             {0.3f, dtt::NmsMode::PerObject});
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].score, 90);
  EXPECT_EQ(kept[1].score, 70);
}

TEST(Nms, KeptIndicesPointIntoTheInputAndTheCapComesAfterSuppression) {
  const std::vector<dtt::Match> in = {det(0, 70, {100, 0, 10, 10}), det(0, 90, {0, 0, 10, 10}),
                                      det(0, 85, {1, 0, 10, 10}), det(1, 80, {0, 0, 10, 10}),
                                      det(0, 60, {200, 0, 10, 10})};
  dtt::NmsOptions o;
  o.iou = 0.5f;
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{1, 3, 0, 4})) << "per object: 85 is suppressed by 90";
  o.max_detections = 2;
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{1, 3})) << "the best two of the kept, not of the raw";
  o.mode = dtt::NmsMode::AcrossObjects;
  o.max_detections = 0;
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{1, 0, 4}));
  o.iou = 1.0f;  // off: every detection, best first, still capped
  o.max_detections = 3;
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{1, 2, 3}));
  const auto kept = dtt::nms(in, o);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[1].score, 85);
}

TEST(Nms, PerObjectCapKeepsTheBestOfEachAndTheCappedStillSuppress) {
  // Object 0: 90, 85 (apart), 80 (apart); object 1: 88 on top of object 0's 90, and 70 apart.
  const std::vector<dtt::Match> in = {det(0, 90, {0, 0, 10, 10}),  det(0, 85, {50, 0, 10, 10}),
                                      det(0, 80, {100, 0, 10, 10}), det(1, 88, {1, 0, 10, 10}),
                                      det(1, 70, {200, 0, 10, 10}), det(0, 60, {150, 0, 10, 10})};
  dtt::NmsOptions o;
  o.iou = 0.5f;
  o.max_per_object = 1;
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{0, 3})) << "the best of each object";
  o.max_per_object = 2;
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{0, 3, 1, 4}));
  o.max_detections = 3;  // both caps: the frame's comes after the object's
  EXPECT_EQ(dtt::nmsKeep(in, o), (std::vector<size_t>{0, 3, 1}));
  o.max_detections = 0;
  o.max_per_object = 0;
  EXPECT_EQ(dtt::nmsKeep(in, o).size(), 6u) << "0: no cap";
  // Across objects, object 0's 90 suppresses object 1's 88. Capped at one per object, object 1's
  // 88 is still suppressed: the cap comes after NMS, as when it is applied to NMS's output.
  const std::vector<dtt::Match> across = {det(0, 95, {60, 0, 10, 10}), det(0, 90, {0, 0, 10, 10}),
                                          det(1, 88, {1, 0, 10, 10}), det(1, 70, {200, 0, 10, 10})};
  o.mode = dtt::NmsMode::AcrossObjects;
  o.max_per_object = 1;
  EXPECT_EQ(dtt::nmsKeep(across, o), (std::vector<size_t>{0, 3}));
}

TEST(Nms, DefaultsAreTheSharedOnes) {
  const dtt::NmsOptions o;
  EXPECT_EQ(o.iou, dtt::defaults::kNmsIou);
  EXPECT_EQ(o.mode, dtt::NmsMode::PerObject);
  EXPECT_EQ(o.max_detections, dtt::defaults::kMaxDetections);
  EXPECT_EQ(o.max_per_object, 0);
}

TEST(Nms, ModeNames) {
  for (auto mode : {dtt::NmsMode::PerObject, dtt::NmsMode::AcrossObjects, dtt::NmsMode::LargestWins}) {
    dtt::NmsMode back;
    ASSERT_TRUE(dtt::parseNmsMode(dtt::nmsModeName(mode), back));
    EXPECT_EQ(back, mode);
  }
  dtt::NmsMode m;
  EXPECT_FALSE(dtt::parseNmsMode("largest", m));
  EXPECT_FALSE(dtt::parseNmsMode("", m));
}

}  // namespace
