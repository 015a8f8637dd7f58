// Drawing detections as a person expects from a shape matcher: the part's contour at its found
// pose, its rotated box, the box and a label; shared by dttoverlay and dtt-detect --annotate.
// Drawing is split into primitives (frame pixels) and their rendering, so that an element can
// render them on any plane of any video format at that plane's scale.
#pragma once

#include "dtt/model.hpp"

#include <string>
#include <vector>

namespace dtt {

// What to draw; the values are dttoverlay's `draw` flags too.
enum DrawFlags : unsigned {
  kDrawBox = 1u << 0,       // axis-aligned box
  kDrawRotatedBox = 1u << 1,
  kDrawContour = 1u << 2,   // the shape's outline at the placement, else the template's features
  kDrawLabel = 1u << 3,     // object name and score
  kDrawFeatures = 1u << 4,  // the matched template's features, coloured by orientation
  kDrawPose = 1u << 5,      // 6D pose axes (posed templates and a camera)
};
constexpr unsigned kDrawDefault = kDrawBox | kDrawLabel | kDrawPose;

// "box+rbox+contour+label+features+pose" (any subset, '+' or ',' between); false on junk.
bool parseDrawFlags(const std::string& s, unsigned& flags);

struct DrawPrimitive {
  enum Kind { Polyline, Dot, Text } kind = Polyline;
  cv::Scalar colour;             // BGR
  std::vector<cv::Point2f> points;
  bool closed = true;            // Polyline
  float size = 2;                // line thickness, dot radius, or text height scale (x 0.5)
  std::string text;
};

// A stable colour per object id (BGR).
cv::Scalar objectColour(int object_id);

// The primitives of one detection. `model` may be null (then no contour from the shape, features
// or pose axes); `pose` and `camera` give the axes when valid.
std::vector<DrawPrimitive> detectionPrimitives(const Model* model, const Match& m, const std::string& label,
                                               const Pose* pose, const Camera* camera, unsigned flags,
                                               int thickness = 2);

// Renders on a BGR (or grey) image whose pixels are `scale` times the frame's (a chroma plane is
// 0.5), in `colour` (the primitive's own when negative).
void renderPrimitive(cv::Mat& image, const DrawPrimitive& p, double scale = 1.0, const cv::Scalar* colour = nullptr);

// Every detection of `matches` drawn on a BGR image (dtt-detect --annotate).
void drawDetections(cv::Mat& bgr, const Model& model, const std::vector<Match>& matches, unsigned flags,
                    const Camera* camera = nullptr, int thickness = 2);

}  // namespace dtt
