// The detection defaults, in one place: the tools (dtt-detect, dtt-eval's helpers), the elements
// (dttmatch, dttnms) and the dttdetect bin all take them from here, so that the same model on the
// same frames gives the same detections whichever of them runs it.
#pragma once

namespace dtt::defaults {

// Minimum full-resolution score of a detection, percent.
constexpr float kThreshold = 80.0f;
// Colour check off: it needs colour frames and a model learnt from colour images or meshes.
constexpr float kColorCheck = 0.0f;
// NMS: a detection suppresses the weaker ones of the same object whose boxes overlap it by more
// than this IoU. Per object, because in multi-object scenes (LM-O) objects occlude each other and
// their boxes overlap: suppressing across objects would delete true detections of the occluded
// one. 0.4 is what the LM-O benchmark measures at (bench/lmo, all 100 frames).
constexpr float kNmsIou = 0.4f;
// All detections that survive NMS (0 = no cap). A cap is applied after NMS.
constexpr int kMaxDetections = 0;
constexpr int kThreads = 1;
// First-match after a ranking (MatchOptions::rank_confidence): a match ends the search once the
// objects tried hold 70 % of the ranking's scores. 0 (the paper's rule: stop at the first match)
// loses 2.5-4 points of recall against matching every object on the ranking benchmark, because
// a false positive of a wrongly ranked object ends the search; 0.7 is the smallest tenth that
// keeps it within 2 points on every set and model there (bench/rank, docs/RANKING.md).
constexpr float kRankConfidence = 0.7f;
// DTT-OPT (MatchOptions::cascade_best): every member of a cascade whose candidates lie near a
// passing window goes on (0); see docs/DTT.md for what fewer members a window buy and cost.
constexpr int kCascadeBest = 0;

}  // namespace dtt::defaults
