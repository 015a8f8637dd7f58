#include "dtt/learn/feature_tuning.hpp"

#include "dtt/learn/feature_svm.hpp"

#include <algorithm>
#include <stdexcept>

namespace dtt::learn {
namespace {

// The evenly spread windows where the level fits, and each one's response per feature.
std::vector<std::vector<uint8_t>> responses(const TemplateLevel& level, const NegativePool& pool, int l,
                                            const TuningOptions& o) {
  std::vector<std::vector<uint8_t>> out;
  const size_t want = static_cast<size_t>(std::max(1, o.windows));
  const size_t stride = std::max<size_t>(1, pool.windows.size() / want);
  for (size_t k = 0; k < pool.windows.size() && out.size() < want; k += stride) {
    if (!fits(pool, k, l, level.width, level.height)) continue;
    out.emplace_back(level.features.size());
    andWindow(pool, k, l, level, out.back().data());
  }
  return out;
}

double errorOf(const std::vector<std::vector<uint8_t>>& resp, const std::vector<int>& kept, float error_score) {
  if (resp.empty() || kept.empty()) return 0;
  size_t errors = 0;
  const double limit = error_score / 100.0 * kMaxResponse * static_cast<double>(kept.size());
  for (const auto& r : resp) {
    int sum = 0;
    for (int i : kept) sum += r[i];
    errors += sum > limit;
  }
  return static_cast<double>(errors) / resp.size();
}

}  // namespace

double poolError(const TemplateLevel& level, const NegativePool& pool, int l, const TuningOptions& o) {
  if (l < 0 || l >= pool.levels()) throw std::invalid_argument("feature tuning: the pool lacks that level");
  std::vector<int> all(level.features.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return errorOf(responses(level, pool, l, o), all, o.error_score);
}

TuningResult tuneFeatureCount(TemplateLevel& level, const std::vector<int>& ranked, int R, const NegativePool& pool,
                              int l, const TuningOptions& o) {
  if (l < 0 || l >= pool.levels()) throw std::invalid_argument("feature tuning: the pool lacks that level");
  for (int i : ranked)
    if (i < 0 || i >= static_cast<int>(level.features.size()))
      throw std::invalid_argument("feature tuning: a ranked index names no feature");
  TuningResult res;
  res.before = static_cast<int>(ranked.size());
  const int lo = std::max(1, std::min<int>(R - o.r, static_cast<int>(ranked.size())));
  const int mid = std::min<int>(R, static_cast<int>(ranked.size()));
  const auto resp = responses(level, pool, l, o);
  res.target = errorOf(resp, std::vector<int>(ranked.begin(), ranked.begin() + mid), o.error_score);
  // Drop from the end (lowest weight) while the error stays within the target.
  int k = static_cast<int>(ranked.size());
  double err = errorOf(resp, ranked, o.error_score);
  while (k > lo) {
    const double e = errorOf(resp, std::vector<int>(ranked.begin(), ranked.begin() + (k - 1)), o.error_score);
    if (e > res.target) break;
    --k;
    err = e;
  }
  if (err > res.target) {  // more features erred more here: the plain R-feature selection
    k = mid;
    err = res.target;
  }
  res.after = k;
  res.error = err;
  level = keepFeatures(level, std::vector<int>(ranked.begin(), ranked.begin() + k));
  return res;
}

}  // namespace dtt::learn
