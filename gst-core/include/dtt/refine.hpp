// Sub-pixel, sub-degree refinement of image-learnt matches: position, angle and scale together,
// by Gauss-Newton on the distances from the shape's edge points (dtt/shape.hpp) to the frame's
// edges along their normals (point-to-line ICP of a 2D similarity), coarse to fine.
#pragma once

#include "dtt/model.hpp"

#include <string>
#include <vector>

namespace dtt {

// The values are the elements' enum values too.
enum class RefineMode {
  None = 0,
  Fast = 1,  // <= 128 edge points, two stages of two iterations: about a tenth of a pixel
  Full = 2,  // every edge point, three stages until converged: a few hundredths of a pixel
};

bool parseRefineMode(const std::string& s, RefineMode& mode);  // "none", "fast", "full"
const char* refineModeName(RefineMode mode);

struct RefineOptions {
  RefineMode mode = RefineMode::None;
  // refineMatches: per object, a match whose rotated box overlaps a better one's by more than
  // this IoU is a duplicate of it and is dropped unrefined (refinement would move both onto the
  // same part), so refinement runs once a part.
  float duplicate_iou = 0.5f;
  // Verification: a refined match must find the frame's edges within a pixel at this fraction of
  // its shape's edge points (Match::fit), or it is dropped, as is a match whose refinement fails.
  // 0.5 = most of the outline is seen: true parts keep it under the 30 % occlusion of a pile,
  // while partial matches on clutter or on neighbouring parts lie below (docs/REFINE.md).
  // 0 keeps every match, refined or not.
  float min_fit = 0.5f;
};

// Refines m's placement on `gray` (CV_8U). On success updates placement, rbox, box (the placed
// outline's bounding box), refined and fit, and returns true; returns false and leaves m as it
// was when its template has no shape, too few edges are found, or the fit runs away (more than
// 20 % in scale, 15 degrees or half the part's size from where it started).
bool refineMatch(const cv::Mat& gray, const Model& model, Match& m, RefineMode mode);

// Drops duplicates (above), then refines the rest and drops those that fail verification; frames
// may be grey, BGR or BGRA 8-bit. Matches without a shape pass unchanged. Order: best score first.
std::vector<Match> refineMatches(const cv::Mat& frame, const Model& model, const std::vector<Match>& matches,
                                 const RefineOptions& options);

}  // namespace dtt
