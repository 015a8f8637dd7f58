#include "dtt/learn/boost.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dtt::learn {

std::vector<WeakClassifier> adaBoost(const ScoreTable& t, const BoostOptions& o) {
  const size_t n = t.samples();
  if (t.raw.size() != t.features.size()) throw std::invalid_argument("boosting: score table sizes differ");
  for (const auto& r : t.raw)
    if (r.size() != n) throw std::invalid_argument("boosting: score table sizes differ");
  size_t pos = 0;
  for (uint8_t p : t.positive) pos += p ? 1 : 0;
  if (pos == 0 || pos == n) throw std::invalid_argument("boosting: needs positives and negatives");
  std::vector<double> w(n);
  for (size_t i = 0; i < n; ++i) w[i] = t.positive[i] ? 0.5 / pos : 0.5 / (n - pos);
  std::vector<WeakClassifier> out;
  std::vector<double> hp, hn;  // weight of positives / negatives per raw score
  for (int round = 0; round < o.rounds; ++round) {
    WeakClassifier best;
    best.error = 2;
    for (size_t c = 0; c < t.raw.size(); ++c) {
      const int max_raw = 4 * t.features[c];
      hp.assign(static_cast<size_t>(max_raw) + 2, 0.0);
      hn.assign(static_cast<size_t>(max_raw) + 2, 0.0);
      double total_pos = 0;
      for (size_t i = 0; i < n; ++i) {
        const int r = std::min<int>(t.raw[c][i], max_raw);
        if (t.positive[i]) { hp[r] += w[i]; total_pos += w[i]; }
        else hn[r] += w[i];
      }
      // Sweep tau from high to low: error = positives below tau + negatives at or above it.
      double pos_above = 0, neg_above = 0;
      for (int tau = max_raw; tau >= 1; --tau) {
        pos_above += hp[tau];
        neg_above += hn[tau];
        const double err = (total_pos - pos_above) + neg_above;
        if (err < best.error - 1e-12) {
          best.error = err;
          best.candidate = static_cast<int>(c);
          best.raw_tau = tau;
        }
      }
    }
    if (best.candidate < 0 || best.error >= 0.5) break;
    const double e = std::max(best.error, 1e-9);
    const double beta = e / (1 - e);
    best.alpha = std::log(1 / beta);
    out.push_back(best);
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
      const bool fires = t.raw[best.candidate][i] >= best.raw_tau;
      if (fires == static_cast<bool>(t.positive[i])) w[i] *= beta;
      sum += w[i];
    }
    for (double& v : w) v /= sum;
    if (best.error <= 1e-9) break;
  }
  return out;
}

}  // namespace dtt::learn
