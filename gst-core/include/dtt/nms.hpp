// Non-maximum suppression of detections.
#pragma once

#include "dtt/defaults.hpp"
#include "dtt/types.hpp"

#include <string>
#include <vector>

namespace dtt {

// The values are the dttnms element's enum values too.
enum class NmsMode {
  PerObject = 0,      // a detection suppresses overlapping ones of the same object only
  AcrossObjects = 1,  // the best-scoring detection suppresses overlapping ones of every object
  LargestWins = 2,    // DTT paper: the largest box wins; overlap is intersection over the smaller box
};

// How two detections' overlap is measured. The values are the dttnms element's enum values too.
enum class NmsOverlap {
  Box = 0,         // axis-aligned boxes
  RotatedBox = 1,  // Match::rbox (cv::rotatedRectangleIntersection): fits elongated parts at any angle
  Mask = 2,        // the parts' outlines at their placements (dtt/shape.hpp), rasterized; needs the
                   // model, and uses the rotated box of a match whose template has no shape
};

struct NmsOptions {
  float iou = defaults::kNmsIou;  // overlap above which the weaker detection goes; >= 1 = no NMS
  NmsMode mode = NmsMode::PerObject;
  NmsOverlap overlap = NmsOverlap::Box;
  int max_detections = defaults::kMaxDetections;  // keep the best N after NMS (0 = all)
  // Keep the best N of each object after NMS (0 = all). The ones beyond still suppress others,
  // as in NMS followed by a cap. Bounds the work of what follows (dttverify: a crop each).
  int max_per_object = 0;
};

// "per-object", "across-objects" or "largest-wins"; false otherwise.
bool parseNmsMode(const std::string& s, NmsMode& mode);
const char* nmsModeName(NmsMode mode);
// "box", "rbox" or "mask"; false otherwise.
bool parseNmsOverlap(const std::string& s, NmsOverlap& overlap);
const char* nmsOverlapName(NmsOverlap overlap);

float iou(const cv::Rect& a, const cv::Rect& b);
float rotatedIou(const cv::RotatedRect& a, const cv::RotatedRect& b);

struct Model;

// Indices into `matches` of the kept detections, best first (by score; by area then score for
// LargestWins), at most options.max_detections of them and options.max_per_object of each
// object when those are set. `model` gives the
// outlines for NmsOverlap::Mask (without it Mask measures rotated boxes).
std::vector<size_t> nmsKeep(const std::vector<Match>& matches, const NmsOptions& options,
                            const Model* model = nullptr);
// The kept detections themselves, in nmsKeep's order.
std::vector<Match> nms(const std::vector<Match>& matches, const NmsOptions& options, const Model* model = nullptr);

}  // namespace dtt
