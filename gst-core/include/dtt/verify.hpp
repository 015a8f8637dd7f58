// Verification of detections by the object ranker (dtt/rank.hpp): the network that ranks objects
// for a region (Mercier et al. 2017) also says how likely each detection's own object is in the
// detection's box. Template matching and the network fail on different things: a template's
// sparse gradients fire on clutter and on other objects' edges, while the network sees colour
// and texture. On LM-O the sum lifts mean AP@0.5 from 0.198 to 0.280 (docs/DTT.md,
// "Verification by the ranker").
#pragma once

#include "dtt/model.hpp"
#include "dtt/rank.hpp"
#include "dtt/types.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace dtt {

struct VerifyOptions {
  // Score points per nat of the ranker's probability: score += weight * ln(max(p, floor)). A
  // detection the network is sure of keeps its score; one it gives chance odds among 8 objects
  // loses weight * ln 8 (4.2 points at 2).
  double weight = 2.0;
  double floor = 1e-4;    // lowest probability counted: a penalty of at most weight * ln(1 / floor)
  float threshold = 0;    // drop detections whose verified score falls below it (0 keeps all)
};

struct VerifyStats {
  int crops = 0;          // detections the network saw
  int skipped = 0;        // detections of objects the ranker has no prototype for, or with empty
                          // boxes (kept unchanged)
  int dropped = 0;        // verified scores below the threshold
  double ms = 0;          // wall time of the crops and the network
};

// Throws std::invalid_argument naming the bad value.
void validateVerifyOptions(const VerifyOptions& options);

// Rescores `matches` (of `model`, in `image`, the frame they were found in: BGR or grey) by the
// ranker on each match's box, in one network call, and returns them best first. Detections of
// objects the ranker does not know keep their score. Run it after NMS: it costs one network
// crop a detection (about 2 ms on one core for the committed LM-O ranker).
// The same for detections known by name, box and score (e.g. read back off a buffer's metas):
// the verified score of each, in input order; objects the ranker does not know (or empty boxes)
// keep their score. Applies no threshold.
std::vector<float> verifiedScores(const std::vector<std::string>& objects, const std::vector<cv::Rect2d>& boxes,
                                  const std::vector<float>& scores, const Ranker& ranker, const cv::Mat& image,
                                  const VerifyOptions& options = VerifyOptions(), VerifyStats* stats = nullptr);

std::vector<Match> verifyByRanking(const std::vector<Match>& matches, const Model& model, const Ranker& ranker,
                                   const cv::Mat& image, const VerifyOptions& options = VerifyOptions(),
                                   VerifyStats* stats = nullptr);

}  // namespace dtt
