// C++ side of the detection metadata: vectors, and conversions between the buffers' detections,
// engine matches and the one detection record (dtt/detection_json.hpp).
#pragma once

#include "dtt/detection_json.hpp"
#include "dtt/gst/detection_meta.h"
#include "dtt/model.hpp"

#include <vector>

namespace dtt::gst {

// All ROI metas of a buffer, in buffer order.
std::vector<DttDetection> detections(GstBuffer* buffer);

// Only the ROIs that dttmatch attached.
std::vector<DttDetection> dttDetections(GstBuffer* buffer);

// The detection of `match`: the fields of its record (makeRecord) plus ids and origin. `object`
// points into the model, so keep the model alive until the detection is attached.
DttDetection fromMatch(const Model& model, const Match& match, const Pose* pose);

// Attaches the detections of `matches` (those at the indices `keep`, in that order, when given)
// with their poses (estimatePose) to a writable buffer, for a frame of width x height; with
// `contour`, each carries its contour (matchContour). The ROI of matches[i] gets id
// dtt_buffer_next_roi_id() + i, as it was before the call.
void attachMatches(GstBuffer* buffer, const Model& model, const std::vector<Match>& matches, guint width,
                   guint height, const std::vector<size_t>* keep = nullptr, bool contour = false);

// The engine match a detection describes (box, rotated box, placement, score, template and
// object ids, origin).
Match toMatch(const DttDetection& d);

// The detection's record; dtt::toJson(toRecord(d)) is its JSON, as dtt-detect writes it.
DetectionRecord toRecord(const DttDetection& d);

}  // namespace dtt::gst
