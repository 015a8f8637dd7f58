// NMS overlap measures (dtt/nms.hpp NmsOverlap): axis-aligned boxes, rotated boxes and the parts'
// outlines (masks), on hand-made elongated parts where they disagree: crossing pins, parallel
// neighbours, a duplicate turned by 180 degrees, and interlocking L shapes.
#include "dtt/model.hpp"
#include "dtt/nms.hpp"
#include "dtt/shape.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <vector>

namespace {

// Shape 0: a long thin pin, 100 x 10, centred on its origin. Shape 1: an L in a 100 x 100 square
// (a left and a bottom bar, 10 wide), centred on its origin: turned by 180 degrees it interlocks
// with itself, sharing its rotated box but only 200 of its 1900 px^2.
dtt::ObjectShape shapeOf(std::vector<cv::Point2f> outline) {
  dtt::ObjectShape s;
  s.object_id = 0;
  s.origin = cv::Point2f(60, 60);
  s.outline = std::move(outline);
  s.rbox = cv::minAreaRect(s.outline);
  return s;
}

struct Parts {
  dtt::Model model;
  int pin(float deg) const { return find(0, deg); }
  int ell(float deg) const { return find(1, deg); }
  int plain() const { return find(-1, 0); }
  int find(int shape, float deg) const {
    for (const dtt::Template& t : model.templates)
      if (t.shape_id == shape && t.rotation == deg) return t.id;
    ADD_FAILURE() << "no template of shape " << shape << " at " << deg;
    return 0;
  }
};

const Parts& parts() {
  static const Parts p = [] {
    Parts ps;
    ps.model.addObject("pin");
    ps.model.shapes.push_back(shapeOf({{-50, -5}, {50, -5}, {50, 5}, {-50, 5}}));
    ps.model.shapes.push_back(shapeOf({{-50, -50}, {-40, -50}, {-40, 40}, {50, 40}, {50, 50}, {-50, 50}}));
    for (int shape : {0, 1})
      for (float deg : {0.0f, 30.0f, 45.0f, 135.0f, 180.0f, 210.0f, 225.0f}) {
        dtt::Template t;
        t.object_id = 0;
        t.rotation = deg;
        t.scale = 1;
        t.anchor = cv::Point2f(0, 0);  // the match's (x, y) is where the shape's origin lands
        t.shape_id = shape;
        ps.model.addTemplate(t);
      }
    dtt::Template t;  // one without a shape
    t.object_id = 0;
    t.box = cv::Rect(-20, -20, 40, 40);
    ps.model.addTemplate(t);
    return ps;
  }();
  return p;
}

// A match of template `tid` with the shape's origin at (x, y), placed (rbox, placement) as the
// matcher places it, with the part's axis-aligned box as its box.
dtt::Match at(int tid, int x, int y, float score, int object = 0) {
  const dtt::Model& model = parts().model;
  dtt::Match m;
  m.template_id = tid;
  m.object_id = object;
  m.score = score;
  m.x = x;
  m.y = y;
  m.box = model.templates[tid].box + cv::Point(x, y);
  dtt::placeMatch(model, m);
  if (m.placed) m.box = cv::boundingRect(dtt::placeOutline(model.shapes[model.templates[tid].shape_id], m.placement));
  return m;
}

size_t keptBy(const std::vector<dtt::Match>& ms, dtt::NmsOverlap overlap, const dtt::Model* model,
              dtt::NmsMode mode = dtt::NmsMode::PerObject, float iou = 0.4f) {
  dtt::NmsOptions o;
  o.iou = iou;
  o.mode = mode;
  o.overlap = overlap;
  return dtt::nmsKeep(ms, o, model).size();
}

TEST(RotatedIou, HandCases) {
  const cv::RotatedRect a(cv::Point2f(50, 50), cv::Size2f(10, 10), 0);
  EXPECT_NEAR(dtt::rotatedIou(a, a), 1.0f, 1e-5);
  for (float deg : {0.0f, 17.0f, 45.0f, 90.0f, -63.5f}) {
    const cv::RotatedRect r(cv::Point2f(120.5f, 80.25f), cv::Size2f(60, 8), deg);
    EXPECT_NEAR(dtt::rotatedIou(r, r), 1.0f, 1e-4) << deg;
    // Turned by 180 degrees it is the same rectangle.
    EXPECT_NEAR(dtt::rotatedIou(r, cv::RotatedRect(r.center, r.size, deg + 180)), 1.0f, 1e-4) << deg;
    // The same rectangle described with width and height swapped and the angle turned by 90.
    EXPECT_NEAR(dtt::rotatedIou(r, cv::RotatedRect(r.center, cv::Size2f(8, 60), deg + 90)), 1.0f, 1e-4) << deg;
  }
  EXPECT_FLOAT_EQ(dtt::rotatedIou(a, cv::RotatedRect(cv::Point2f(80, 50), cv::Size2f(10, 10), 0)), 0.0f) << "disjoint";
  EXPECT_FLOAT_EQ(dtt::rotatedIou(a, cv::RotatedRect(cv::Point2f(50, 500), cv::Size2f(10, 10), 30)), 0.0f);
  // Half shifted: 50 of 150.
  EXPECT_NEAR(dtt::rotatedIou(a, cv::RotatedRect(cv::Point2f(55, 50), cv::Size2f(10, 10), 0)), 1.0f / 3, 1e-4);
  EXPECT_NEAR(dtt::rotatedIou(a, cv::RotatedRect(cv::Point2f(50, 45), cv::Size2f(10, 10), 0)), 1.0f / 3, 1e-4);
  // Half shifted along a turned box's long side (OpenCV's angle is clockwise: the width runs along
  // (cos, sin) on screen): 100 of 300.
  const double r = 30 * CV_PI / 180;
  const cv::RotatedRect b(cv::Point2f(200, 100), cv::Size2f(20, 10), 30);
  const cv::RotatedRect c(cv::Point2f(static_cast<float>(200 + 10 * std::cos(r)), static_cast<float>(100 + 10 * std::sin(r))),
                          cv::Size2f(20, 10), 30);
  EXPECT_NEAR(dtt::rotatedIou(b, c), 1.0f / 3, 1e-3);
  EXPECT_NEAR(dtt::rotatedIou(c, b), dtt::rotatedIou(b, c), 1e-6) << "symmetric";
  // A thin cross: the 10 x 10 middle of 1900.
  EXPECT_NEAR(dtt::rotatedIou(cv::RotatedRect(cv::Point2f(0, 0), cv::Size2f(100, 10), 45),
                              cv::RotatedRect(cv::Point2f(0, 0), cv::Size2f(100, 10), -45)),
              100.0f / 1900, 1e-3);
  // One inside the other: the small one's area over the large one's.
  EXPECT_NEAR(dtt::rotatedIou(cv::RotatedRect(cv::Point2f(0, 0), cv::Size2f(40, 20), 20),
                              cv::RotatedRect(cv::Point2f(1, 1), cv::Size2f(10, 5), 20)),
              50.0f / 800, 1e-3);
  // Empty rectangles overlap nothing.
  EXPECT_FLOAT_EQ(dtt::rotatedIou(cv::RotatedRect(), cv::RotatedRect()), 0.0f);
  EXPECT_FLOAT_EQ(dtt::rotatedIou(a, cv::RotatedRect(a.center, cv::Size2f(0, 0), 0)), 0.0f);
}

TEST(NmsOverlap, NamesAndValues) {
  for (dtt::NmsOverlap o : {dtt::NmsOverlap::Box, dtt::NmsOverlap::RotatedBox, dtt::NmsOverlap::Mask}) {
    dtt::NmsOverlap back = dtt::NmsOverlap::Box;
    ASSERT_TRUE(dtt::parseNmsOverlap(dtt::nmsOverlapName(o), back)) << dtt::nmsOverlapName(o);
    EXPECT_EQ(back, o);
  }
  EXPECT_STREQ(dtt::nmsOverlapName(dtt::NmsOverlap::Box), "box");
  EXPECT_STREQ(dtt::nmsOverlapName(dtt::NmsOverlap::RotatedBox), "rbox");
  EXPECT_STREQ(dtt::nmsOverlapName(dtt::NmsOverlap::Mask), "mask");
  // The dttnms element's enum values.
  EXPECT_EQ(static_cast<int>(dtt::NmsOverlap::Box), 0);
  EXPECT_EQ(static_cast<int>(dtt::NmsOverlap::RotatedBox), 1);
  EXPECT_EQ(static_cast<int>(dtt::NmsOverlap::Mask), 2);
  dtt::NmsOverlap o = dtt::NmsOverlap::Mask;
  for (const char* junk : {"", "Box", "BOX", "rotated", "rotated-box", "masks", "rbox ", " mask", "1", "box,mask"})
    EXPECT_FALSE(dtt::parseNmsOverlap(junk, o)) << "'" << junk << "'";
  EXPECT_EQ(dtt::NmsOptions().overlap, dtt::NmsOverlap::Box) << "the default stays the axis-aligned box";
}

// The hand-made parts are what they should be: placement and rotated box follow the template.
TEST(NmsOverlap, HandMadePartsArePlaced) {
  const Parts& p = parts();
  ASSERT_EQ(dtt::validateShapes(p.model), "");
  const dtt::Match m = at(p.pin(45), 200, 150, 90);
  ASSERT_TRUE(m.placed);
  EXPECT_EQ(m.placement.x, 200);
  EXPECT_EQ(m.placement.y, 150);
  EXPECT_EQ(m.placement.angle, 45);
  EXPECT_NEAR(m.rbox.size.area(), 1000, 1e-3);
  EXPECT_NEAR(m.rbox.center.x, 200, 1e-4);
  EXPECT_NEAR(m.rbox.center.y, 150, 1e-4);
  EXPECT_NEAR(m.box.width, 78, 1.5);  // (100 + 10) / sqrt(2)
  EXPECT_NEAR(m.box.height, 78, 1.5);
  // Counter-clockwise on screen: the pin's +x end goes up and right.
  const std::vector<cv::Point2f> outline = dtt::placeOutline(p.model.shapes[0], m.placement);
  ASSERT_EQ(outline.size(), 4u);
  EXPECT_NEAR(outline[1].x, 200 + 50 * std::sqrt(0.5) - 5 * std::sqrt(0.5), 1e-3);  // (50, -5)
  EXPECT_NEAR(outline[1].y, 150 - 50 * std::sqrt(0.5) - 5 * std::sqrt(0.5), 1e-3);
  // Without a shape: the box at angle 0.
  const dtt::Match q = at(p.plain(), 300, 300, 80);
  EXPECT_FALSE(q.placed);
  EXPECT_EQ(q.rbox.center, cv::Point2f(300, 300));
  EXPECT_EQ(q.rbox.size, cv::Size2f(40, 40));
  EXPECT_EQ(q.rbox.angle, 0.0f);
}

// Two pins crossing at 90 degrees about one centre, each at 45 degrees to the axes: their boxes are
// the same square (IoU ~1), their rotated boxes share only the middle (100 / 1900).
TEST(NmsOverlap, CrossingPinsAreTwoPartsUnlessBoxesAreMeasured) {
  const Parts& p = parts();
  const std::vector<dtt::Match> ms = {at(p.pin(45), 200, 200, 90), at(p.pin(135), 200, 200, 85)};
  EXPECT_GT(dtt::iou(ms[0].box, ms[1].box), 0.9f);
  EXPECT_NEAR(dtt::rotatedIou(ms[0].rbox, ms[1].rbox), 100.0f / 1900, 2e-3);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model), 2u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 2u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, nullptr), 2u) << "without the model Mask measures rotated boxes";
  dtt::NmsOptions o;
  o.overlap = dtt::NmsOverlap::Box;
  const std::vector<size_t> kept = dtt::nmsKeep(ms, o, &p.model);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0], 0u) << "the better one stays";
  // Across objects likewise.
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model, dtt::NmsMode::AcrossObjects), 2u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model, dtt::NmsMode::AcrossObjects), 1u);
}

// Two pins at 45 degrees side by side, 14 px apart across their length (4 px of table between
// them): their boxes overlap by about 0.6, their rotated boxes and outlines not at all.
TEST(NmsOverlap, ParallelNeighboursAreTwoPartsUnlessBoxesAreMeasured) {
  const Parts& p = parts();
  const std::vector<dtt::Match> ms = {at(p.pin(45), 200, 200, 90), at(p.pin(45), 210, 210, 88)};
  EXPECT_GT(dtt::iou(ms[0].box, ms[1].box), 0.5f);
  EXPECT_FLOAT_EQ(dtt::rotatedIou(ms[0].rbox, ms[1].rbox), 0.0f);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model), 2u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 2u);
  // A true neighbour on the pin itself, shifted 3 px along its length, is a duplicate for all three.
  const std::vector<dtt::Match> dup = {at(p.pin(45), 200, 200, 90), at(p.pin(45), 202, 198, 88)};
  EXPECT_EQ(keptBy(dup, dtt::NmsOverlap::Box, &p.model), 1u);
  EXPECT_EQ(keptBy(dup, dtt::NmsOverlap::RotatedBox, &p.model), 1u);
  EXPECT_EQ(keptBy(dup, dtt::NmsOverlap::Mask, &p.model), 1u);
}

// The same pin found by the template turned by 180 degrees (a symmetric part): one part.
TEST(NmsOverlap, ADuplicateTurnedByHalfATurnIsSuppressed) {
  const Parts& p = parts();
  const std::vector<dtt::Match> ms = {at(p.pin(45), 200, 200, 90), at(p.pin(225), 200, 200, 86)};
  EXPECT_NEAR(dtt::rotatedIou(ms[0].rbox, ms[1].rbox), 1.0f, 1e-3);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 1u);
  // Different objects under PerObject are never compared.
  std::vector<dtt::Match> two = ms;
  two[1].object_id = 1;
  EXPECT_EQ(keptBy(two, dtt::NmsOverlap::RotatedBox, &p.model), 2u);
  EXPECT_EQ(keptBy(two, dtt::NmsOverlap::RotatedBox, &p.model, dtt::NmsMode::AcrossObjects), 1u);
}

// Interlocking L shapes (one turned by 180 degrees about the other's centre) share their box and
// their rotated box, but only 200 of 3600 px^2 of outline: only Mask sees two parts.
TEST(NmsOverlap, MaskSeesInterlockingShapes) {
  const Parts& p = parts();
  const std::vector<dtt::Match> ms = {at(p.ell(0), 200, 200, 90), at(p.ell(180), 200, 200, 89)};
  EXPECT_EQ(ms[0].box, ms[1].box);
  EXPECT_NEAR(dtt::rotatedIou(ms[0].rbox, ms[1].rbox), 1.0f, 1e-3);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 2u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, nullptr), 1u) << "without the model: rotated boxes";
  // The rasterized overlap is about 200 / 3600 = 0.056: suppressed at an IoU threshold of 0.05,
  // kept at 0.07.
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model, dtt::NmsMode::PerObject, 0.04f), 1u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model, dtt::NmsMode::PerObject, 0.07f), 2u);
  // At 30 and 210 degrees too (their axis-aligned boxes differ there: the L lacks a corner).
  const std::vector<dtt::Match> turned = {at(p.ell(30), 200, 200, 90), at(p.ell(210), 200, 200, 89)};
  EXPECT_NEAR(dtt::rotatedIou(turned[0].rbox, turned[1].rbox), 1.0f, 1e-3);
  EXPECT_EQ(keptBy(turned, dtt::NmsOverlap::RotatedBox, &p.model), 1u);
  EXPECT_EQ(keptBy(turned, dtt::NmsOverlap::Mask, &p.model), 2u);
  // The same L twice: one.
  const std::vector<dtt::Match> same = {at(p.ell(30), 200, 200, 90), at(p.ell(30), 201, 200, 89)};
  EXPECT_EQ(keptBy(same, dtt::NmsOverlap::Mask, &p.model), 1u);
}

// Mask uses the rotated box of a match whose template has no shape.
TEST(NmsOverlap, MaskFallsBackToTheRotatedBox) {
  const Parts& p = parts();
  std::vector<dtt::Match> ms = {at(p.plain(), 200, 200, 90), at(p.plain(), 200, 200, 80)};
  ms[0].rbox = cv::RotatedRect(cv::Point2f(200, 200), cv::Size2f(100, 10), 45);
  ms[1].rbox = cv::RotatedRect(cv::Point2f(200, 200), cv::Size2f(100, 10), -45);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model), 1u) << "same box";
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model), 2u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 2u);
  ms[1].rbox = ms[0].rbox;
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 1u);
  // A shape match and a shapeless one on the same pin: the shapeless one's rotated box is the
  // pin's own (cv::RotatedRect's angle is clockwise, the placement's counter-clockwise).
  std::vector<dtt::Match> mixed = {at(p.pin(45), 200, 200, 90), ms[1]};
  mixed[1].rbox = mixed[0].rbox;
  EXPECT_EQ(keptBy(mixed, dtt::NmsOverlap::Mask, &p.model), 1u);
  mixed[1].rbox.angle += 90;  // crossing it
  EXPECT_EQ(keptBy(mixed, dtt::NmsOverlap::Mask, &p.model), 2u);
}

// LargestWins measures with the chosen overlap: intersection over the smaller rotated box, and
// the order by rotated-box (or mask) area.
TEST(NmsOverlap, LargestWinsWithRotatedBoxes) {
  const Parts& p = parts();
  // A small rotated box inside a large one at the same angle: IoU is only 0.06, but it lies inside.
  std::vector<dtt::Match> ms = {at(p.plain(), 200, 200, 95), at(p.plain(), 200, 200, 70)};
  ms[0].rbox = cv::RotatedRect(cv::Point2f(202, 199), cv::Size2f(30, 6), 30);
  ms[1].rbox = cv::RotatedRect(cv::Point2f(200, 200), cv::Size2f(100, 20), 30);
  EXPECT_LT(dtt::rotatedIou(ms[0].rbox, ms[1].rbox), 0.1f);
  dtt::NmsOptions o;
  o.iou = 0.5f;
  o.mode = dtt::NmsMode::LargestWins;
  o.overlap = dtt::NmsOverlap::RotatedBox;
  EXPECT_EQ(dtt::nmsKeep(ms, o), (std::vector<size_t>{1})) << "the larger wins despite its lower score";
  o.mode = dtt::NmsMode::PerObject;
  EXPECT_EQ(dtt::nmsKeep(ms, o).size(), 2u) << "IoU alone keeps both";
  // Order: by rotated-box area under RotatedBox, by box area under Box. A thin diagonal pin has a
  // large axis-aligned box but a small rotated one.
  std::vector<dtt::Match> apart = {at(p.pin(45), 100, 100, 60), at(p.plain(), 400, 400, 90)};
  ASSERT_GT(apart[0].box.area(), apart[1].box.area());
  ASSERT_LT(apart[0].rbox.size.area(), apart[1].rbox.size.area());
  o.mode = dtt::NmsMode::LargestWins;
  o.overlap = dtt::NmsOverlap::Box;
  EXPECT_EQ(dtt::nmsKeep(apart, o), (std::vector<size_t>{0, 1}));
  o.overlap = dtt::NmsOverlap::RotatedBox;
  EXPECT_EQ(dtt::nmsKeep(apart, o), (std::vector<size_t>{1, 0}));
  o.overlap = dtt::NmsOverlap::Mask;
  EXPECT_EQ(dtt::nmsKeep(apart, o, &p.model), (std::vector<size_t>{1, 0}));
  // The old LargestWins case (boxes only) is unchanged.
  std::vector<dtt::Match> boxes = {at(p.plain(), 40, 40, 95), at(p.plain(), 50, 50, 70)};
  boxes[0].box = cv::Rect(20, 20, 40, 40);
  boxes[1].box = cv::Rect(0, 0, 100, 100);
  o.overlap = dtt::NmsOverlap::Box;
  EXPECT_EQ(dtt::nmsKeep(boxes, o), (std::vector<size_t>{1}));
}

// Many pins: every pair compared, each overlap measure, kept order best first.
TEST(NmsOverlap, AGridOfCrossingPairs) {
  const Parts& p = parts();
  std::vector<dtt::Match> ms;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) {
      ms.push_back(at(p.pin(45), 80 + 120 * i, 80 + 120 * j, 90.0f - i - j));
      ms.push_back(at(p.pin(135), 80 + 120 * i, 80 + 120 * j, 80.0f - i - j));
    }
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Box, &p.model), 20u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::RotatedBox, &p.model), 40u);
  EXPECT_EQ(keptBy(ms, dtt::NmsOverlap::Mask, &p.model), 40u);
  dtt::NmsOptions o;
  o.overlap = dtt::NmsOverlap::Mask;
  o.max_detections = 7;
  const std::vector<size_t> kept = dtt::nmsKeep(ms, o, &p.model);
  ASSERT_EQ(kept.size(), 7u);
  for (size_t i = 1; i < kept.size(); ++i) EXPECT_GE(ms[kept[i - 1]].score, ms[kept[i]].score);
}

}  // namespace
