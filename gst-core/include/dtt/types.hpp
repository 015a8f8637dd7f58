// Core value types shared by every engine module.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dtt {

constexpr int kNumOrientations = 8;   // quantized gradient orientations over 0-180 deg
constexpr int kMaxResponse = 4;       // response of an exact orientation match
constexpr int kMaxLevels = 4;         // pyramid levels supported

// Which sensor channel a feature set comes from. Only gradients exist today; depth normals
// (LINEMOD) slot in as another modality without changing the template layout.
enum class Modality : uint8_t { Gradient = 0, DepthNormal = 1 };

// One template feature: a position relative to the template origin at its pyramid level and a
// quantized orientation label (0..7).
struct Feature {
  int16_t x = 0;
  int16_t y = 0;
  uint8_t label = 0;
};

// A colour sample of a template: where (relative to the level-0 origin) and its colour class bit
// (see dtt/color.hpp).
struct ColorSample {
  int16_t x = 0;
  int16_t y = 0;
  uint8_t color = 0;
};

// A rigid 6D pose of the object in the camera frame (OpenCV convention: x right, y down, z forward).
struct Pose {
  bool valid = false;
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d t = cv::Vec3d(0, 0, 0);  // millimetres
};

// The features of a template at one pyramid level. Level 0 is full resolution.
struct TemplateLevel {
  Modality modality = Modality::Gradient;
  int width = 0;   // extent of the features at this level, in that level's pixels
  int height = 0;
  std::vector<Feature> features;
};

// A template: one view of one object. The origin of level l is the level-0 origin divided by 2^l;
// `box` is the object's box relative to the level-0 origin.
struct Template {
  int id = -1;          // index in Model::templates
  int object_id = -1;   // index in Model::objects
  int view_id = 0;      // which training view (image or rendered viewpoint)
  float rotation = 0;   // in-plane rotation, degrees
  float scale = 1;      // scale relative to the training view
  cv::Rect box;         // object bounding box at level 0, relative to the template origin
  Pose pose;            // optional 6D pose of the view
  // Where the object's origin projects, relative to the level-0 origin (valid with `pose`).
  cv::Point2f anchor = cv::Point2f(0, 0);
  std::vector<TemplateLevel> levels;
  std::vector<ColorSample> colors;  // optional colour check; empty = none
  // Index in Model::shapes of the image shape this template was warped from, -1 = none. Then a
  // shape point p lies at anchor + scale * R(rotation) * p relative to the level-0 origin.
  int shape_id = -1;
};

// Pinhole intrinsics in pixels.
struct Camera {
  bool valid = false;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;  // image size the intrinsics belong to (0 = unknown)
};

struct ObjectInfo {
  std::string name;
  std::string source;  // where it was learnt from (image or mesh path), informational
};

// A 2D similarity: p -> (x, y) + scale * R * p, R turning by `angle` degrees counter-clockwise
// on screen (cv::getRotationMatrix2D's sense; y points down). Where an image-learnt part lies.
struct Similarity2D {
  double x = 0, y = 0;   // where the shape's origin lands, pixels
  double angle = 0;      // degrees
  double scale = 1;
  cv::Point2d apply(cv::Point2d p) const;
  cv::Vec2d turn(cv::Vec2d v) const;  // the rotation alone (normals)
};

// A detection: template `template_id` placed with its level-0 origin at (x, y).
struct Match {
  int x = 0;
  int y = 0;
  float score = 0;      // percent, 0..100
  int template_id = -1;
  int object_id = -1;
  cv::Rect box;         // object box in image coordinates
  // Rotated box: for templates with a shape (image-learnt, dtt/shape.hpp) the part's minimal box
  // at its placement; otherwise `box` at angle 0. cv::RotatedRect's angle is clockwise on screen.
  cv::RotatedRect rbox;
  bool placed = false;  // `placement` is known (the template has a shape)
  Similarity2D placement;
  bool refined = false; // placement, rbox and box come from refinement (dtt/refine.hpp)
  float fit = 0;        // refinement: fraction of the shape's edge points found in the frame
};

}  // namespace dtt
