// DTT-OPT step 5: each template's feature count tuned between R - r and R + r. Starting from its
// R + r best features (SVM weight order), the lowest-weight ones are dropped while the template's
// error on the negative pool stays within the target, the error of its plain R-feature selection:
// a discriminative template gets cheaper, a weak one keeps more features.
#pragma once

#include "dtt/learn/negatives.hpp"
#include "dtt/types.hpp"

#include <vector>

namespace dtt::learn {

struct TuningOptions {
  int r = 16;                  // the count moves within R - r .. R + r
  float error_score = 65.0f;   // a negative scoring above this (percent, equation 1) is an error
  int windows = 2000;          // pool windows (where the level fits), evenly spread
};

struct TuningResult {
  int before = 0, after = 0;          // feature counts: R + r offered, kept
  double target = 0, error = 0;       // the error of the R-feature selection, and of the kept one
};

// Error rate of `level` on the pool's windows at pyramid level `l` (a fixed, evenly spread set).
double poolError(const TemplateLevel& level, const NegativePool& pool, int l, const TuningOptions& options);

// `ranked`: `level` holds the R + r candidates and `ranked` their indices, best first. Keeps the
// first k of them, k as small as R - r allows with an error at most the first R's. The level's
// features stay in their original order.
TuningResult tuneFeatureCount(TemplateLevel& level, const std::vector<int>& ranked, int R, const NegativePool& pool,
                              int l, const TuningOptions& options = TuningOptions());

}  // namespace dtt::learn
