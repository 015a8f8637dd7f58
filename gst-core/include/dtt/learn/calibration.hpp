// Calibrated scores (the "thresholds per template" of DTT): a template whose features clutter
// fills easily scores high on clutter, so one threshold passes far more clutter for it than for
// a rich template. Each template's score is mapped so that its clutter quantile lands where the
// model's median template has it, and a full score stays 100.
#pragma once

#include "dtt/learn/negatives.hpp"
#include "dtt/model.hpp"

namespace dtt::learn {

// The detection threshold cuts deep in the clutter's tail, so the quantile is taken there, from
// enough windows that about ten lie above it (docs/DTT.md: 0.95 / 0.99 / 0.999 gave LM-O mean
// AP@0.5 0.171 / 0.187 / 0.198).
struct CalibrationOptions {
  double quantile = 0.999;  // of each template's scores on the pool's windows
  int windows = 10000;      // pool windows per template (where it fits): the default pool's all
};

struct CalibrationStats {
  int templates = 0;
  double reference = 0;             // the median template's quantile (percent)
  double quantile_min = 0, quantile_max = 0;
  double ms = 0;                    // wall time
};

// Sets model.calibration for every template: a = (100 - q_ref) / (100 - q_t), b = 100 (1 - a),
// q_t the template's quantile of level-0 scores on the pool, q_ref their median. Templates that
// fit no pool window keep the identity. The pool must have the model's level-0 spreading.
CalibrationStats calibrateScores(Model& model, const NegativePool& pool,
                                 const CalibrationOptions& options = CalibrationOptions());

}  // namespace dtt::learn
