// Non-maximum suppression of detections.
#pragma once

#include "dtt/types.hpp"

#include <string>
#include <vector>

namespace dtt {

enum class NmsMode {
  PerObject,      // a detection suppresses overlapping ones of the same object only
  AcrossObjects,  // the best-scoring detection suppresses overlapping ones of every object
  LargestWins,    // DTT paper: the largest box wins; overlap is intersection over the smaller box
};

// Parses "per-object", "across-objects" or "largest-wins"; returns false otherwise.
bool parseNmsMode(const std::string& s, NmsMode& mode);
const char* nmsModeName(NmsMode mode);

float iou(const cv::Rect& a, const cv::Rect& b);

// Returns the kept detections, best first (by score; by area then score for LargestWins).
std::vector<Match> nms(std::vector<Match> matches, float iou_threshold, NmsMode mode);

}  // namespace dtt
