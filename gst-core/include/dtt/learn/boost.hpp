// DTT-OPT step 2: a strong classifier per cluster by discrete AdaBoost (Viola-Jones form) over
// template weak classifiers, h_t(window) = 1 when template t scores at least tau_t there
// (equation 3 of Rios-Cabrera & Tuytelaars 2013).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dtt::learn {

// Raw scores (sums of responses, 0..4 * features) of each candidate template on each training
// sample; `features[t]` turns template t's raw scores into percent.
struct ScoreTable {
  std::vector<int> features;                 // per template
  std::vector<std::vector<uint16_t>> raw;    // [template][sample]
  std::vector<uint8_t> positive;             // per sample
  size_t samples() const { return positive.size(); }
};

struct BoostOptions {
  int rounds = 24;  // at most this many weak classifiers
};

struct WeakClassifier {
  int candidate = -1;   // index into the table's templates
  int raw_tau = 0;      // raw score it needs (percent: 100 * raw_tau / (4 * features))
  double alpha = 0;
  double error = 0;     // weighted training error when it was chosen
};

// Rounds stop early when no weak classifier beats chance (error >= 0.5) or one makes no error.
// Positives and negatives start with half the weight each. Deterministic (ties to the lower
// template index, then the higher tau).
std::vector<WeakClassifier> adaBoost(const ScoreTable& table, const BoostOptions& options = BoostOptions());

}  // namespace dtt::learn
