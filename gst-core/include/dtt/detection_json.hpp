// The one JSON shape of a detection, shared by dtt-detect, the dttjson element and dtt-eval.
#pragma once

#include "dtt/model.hpp"

#include <nlohmann/json.hpp>

namespace dtt {

// {"object": "part", "score": 91.5, "box": [x, y, w, h], "template_id": 17, "rotation": 30.0,
//  "scale": 1.0, "view_id": 3} plus "pose": {"R": [9 numbers, row-major], "t": [x, y, z]} when the
// detection carries a pose.
nlohmann::json detectionToJson(const Model& model, const Match& m, const Pose* pose = nullptr);

// Parsed form of that shape (for evaluators). Throws std::runtime_error naming the field.
struct DetectionRecord {
  std::string object;
  float score = 0;
  cv::Rect2d box;
  int template_id = -1;
  float rotation = 0, scale = 1;
  Pose pose;
};
DetectionRecord detectionFromJson(const nlohmann::json& j);

}  // namespace dtt
