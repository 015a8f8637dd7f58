#include "dtt/learn/calibration.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace dtt::learn {

CalibrationStats calibrateScores(Model& m, const NegativePool& pool, const CalibrationOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  requirePoolFor(pool, m.params, 1, "calibration");  // level 0 only
  if (!(o.quantile > 0 && o.quantile < 1)) throw std::invalid_argument("calibration: the quantile must lie in (0, 1)");
  const size_t n = m.templates.size();
  std::vector<double> q(n, -1);
  tbb::parallel_for(size_t(0), n, [&](size_t i) {
    const TemplateLevel& l = m.templates[i].levels[0];
    if (l.features.empty()) return;
    std::vector<uint8_t> resp(l.features.size());
    std::vector<double> scores;
    // Windows spread over the whole pool: a fixed stride, so every template sees the same ones.
    const size_t want = static_cast<size_t>(std::max(1, o.windows));
    const size_t stride = std::max<size_t>(1, pool.windows.size() / want);
    for (size_t k = 0; k < pool.windows.size() && scores.size() < want; k += stride) {
      if (!fits(pool, k, 0, l.width, l.height)) continue;
      andWindow(pool, k, 0, l, resp.data());
      int sum = 0;
      for (uint8_t r : resp) sum += r;
      scores.push_back(100.0 * sum / (kMaxResponse * static_cast<double>(l.features.size())));
    }
    if (scores.size() < 20) return;  // too few to say
    const size_t at = std::min(scores.size() - 1, static_cast<size_t>(std::floor(o.quantile * scores.size())));
    std::nth_element(scores.begin(), scores.begin() + at, scores.end());
    q[i] = scores[at];
  });
  std::vector<double> known;
  for (double v : q)
    if (v >= 0) known.push_back(v);
  CalibrationStats st;
  st.templates = static_cast<int>(known.size());
  m.calibration.assign(n, ScoreCalibration());
  if (!known.empty()) {
    std::sort(known.begin(), known.end());
    st.reference = known[known.size() / 2];
    st.quantile_min = known.front();
    st.quantile_max = known.back();
    for (size_t i = 0; i < n; ++i) {
      if (q[i] < 0) continue;
      const double a = (100.0 - st.reference) / std::max(1.0, 100.0 - q[i]);
      m.calibration[i].a = static_cast<float>(a);
      m.calibration[i].b = static_cast<float>(100.0 * (1.0 - a));
    }
  }
  st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace dtt::learn
