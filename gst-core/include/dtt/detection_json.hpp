// The one record of a detection, and its one JSON shape: dtt-detect, the dttjson element, the
// metadata API and dtt-eval all write and read it through these functions.
#pragma once

#include "dtt/model.hpp"

#include <nlohmann/json.hpp>

namespace dtt {

// {"object": "part", "score": 91.5, "box": [x, y, w, h], "rbox": [cx, cy, w, h, angle],
//  "template_id": 17, "rotation": 30.0, "scale": 1.0, "view_id": 3} plus
//  "pose": {"R": [9 numbers, row-major], "t": [x, y, z]} when the detection carries a pose,
//  "placement": [x, y] (where the part's shape origin lies) for image-learnt parts,
//  "refined": true and "fit": 0..1 when refinement placed it, and "contour": [[x, y], ...] when
// asked for. rbox's angle is cv::RotatedRect's (degrees, clockwise on screen); rotation is the
// part's turn counter-clockwise, as the templates'. The writer rounds score to 0.1, rotation to
// 0.1 and scale to 0.001, or for refined detections to 0.001 degrees and 0.00001; positions to
// 0.001 px.
struct DetectionRecord {
  std::string object;
  float score = 0;        // percent
  cv::Rect2d box;         // pixels; may reach over the frame border
  int template_id = -1;   // -1 when unknown
  float rotation = 0;     // degrees
  float scale = 1;
  int view_id = 0;
  Pose pose;              // valid when the template was posed
  bool has_rbox = false;
  cv::RotatedRect rbox;
  bool placed = false;    // `placement` holds where the shape's origin lies
  cv::Point2d placement;
  bool refined = false;
  float fit = 0;
  std::vector<cv::Point2f> contour;  // empty = not asked for
};

// The record of `m` in `model` (object name, the template's rotation, scale and view), with
// `pose` when it is valid. Unknown ids give object "?" and the template fields' defaults.
// With `contour`, the record carries matchContour's points (dtt/shape.hpp).
DetectionRecord makeRecord(const Model& model, const Match& m, const Pose* pose = nullptr, bool contour = false);

nlohmann::json toJson(const DetectionRecord& r);
// Throws std::runtime_error naming the field that is missing or malformed.
DetectionRecord recordFromJson(const nlohmann::json& j);

// Shorthand for toJson(makeRecord(model, m, pose)).
inline nlohmann::json detectionToJson(const Model& model, const Match& m, const Pose* pose = nullptr) {
  return toJson(makeRecord(model, m, pose));
}

}  // namespace dtt
