// C++ side of the detection metadata: vectors, conversion from engine matches, and the JSON
// shape shared with dtt::detectionToJson.
#pragma once

#include "dtt/detection_json.hpp"
#include "dtt/gst/detection_meta.h"
#include "dtt/model.hpp"

#include <nlohmann/json.hpp>

#include <vector>

namespace dtt::gst {

// All ROI metas of a buffer, in buffer order.
std::vector<DttDetection> detections(GstBuffer* buffer);

// Only the ROIs that dttmatch attached.
std::vector<DttDetection> dttDetections(GstBuffer* buffer);

// The detection of `match` (object name, template details, pose when valid). `object` points into
// the model, so keep the model alive until the detection is attached.
DttDetection fromMatch(const Model& model, const Match& match, const Pose* pose);

// The engine match a detection describes (box, score, template and object ids, origin).
Match toMatch(const DttDetection& d);

// Same fields and rounding as dtt::detectionToJson.
nlohmann::json toJson(const DttDetection& d);

}  // namespace dtt::gst
