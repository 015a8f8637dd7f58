#include "dtt/learn/mip.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dtt::learn {

std::vector<float> mipThresholds(const std::vector<std::vector<uint8_t>>& fires, const std::vector<float>& alpha,
                                 const std::vector<std::vector<int>>& bags, float final_threshold) {
  const size_t stages = fires.size();
  if (alpha.size() != stages) throw std::invalid_argument("MIP: one alpha per stage");
  if (stages == 0 || bags.empty()) return std::vector<float>(stages, 0.0f);
  const size_t windows = fires[0].size();
  for (const auto& f : fires)
    if (f.size() != windows) throw std::invalid_argument("MIP: every stage needs every window");
  auto total = [&](int w) {
    float s = 0;
    for (size_t t = 0; t < stages; ++t) s += fires[t][w] ? alpha[t] : 0.0f;
    return s;
  };
  if (std::isnan(final_threshold)) {  // accept every bag: the worst bag's best window
    final_threshold = std::numeric_limits<float>::infinity();
    for (const auto& b : bags) {
      float best = -std::numeric_limits<float>::infinity();
      for (int w : b) best = std::max(best, total(w));
      if (!b.empty()) final_threshold = std::min(final_threshold, best);
    }
  }
  // Per bag the windows the full classifier accepts; bags it rejects whole do not count.
  std::vector<std::vector<int>> alive;
  for (const auto& b : bags) {
    std::vector<int> a;
    for (int w : b) {
      if (w < 0 || static_cast<size_t>(w) >= windows) throw std::invalid_argument("MIP: a bag names a missing window");
      if (total(w) >= final_threshold) a.push_back(w);
    }
    if (!a.empty()) alive.push_back(std::move(a));
  }
  std::vector<float> reject(stages, 0.0f);
  if (alive.empty()) return reject;
  std::vector<std::vector<float>> partial(alive.size());
  for (size_t b = 0; b < alive.size(); ++b) partial[b].assign(alive[b].size(), 0.0f);
  float previous = -std::numeric_limits<float>::infinity();
  for (size_t t = 0; t < stages; ++t) {
    float r = std::numeric_limits<float>::infinity();
    for (size_t b = 0; b < alive.size(); ++b) {
      float best = -std::numeric_limits<float>::infinity();
      for (size_t i = 0; i < alive[b].size(); ++i) {
        partial[b][i] += fires[t][alive[b][i]] ? alpha[t] : 0.0f;
        best = std::max(best, partial[b][i]);
      }
      r = std::min(r, best);
    }
    r = std::max(r, previous);  // partial scores only grow
    reject[t] = r;
    previous = r;
    for (size_t b = 0; b < alive.size(); ++b) {  // prune the windows below it
      size_t k = 0;
      for (size_t i = 0; i < alive[b].size(); ++i)
        if (partial[b][i] >= r) {
          alive[b][k] = alive[b][i];
          partial[b][k++] = partial[b][i];
        }
      alive[b].resize(k);
      partial[b].resize(k);
    }
  }
  return reject;
}

bool passesCascade(const std::vector<std::vector<uint8_t>>& fires, const std::vector<float>& alpha,
                   const std::vector<float>& reject, size_t w) {
  float s = 0;
  for (size_t t = 0; t < fires.size(); ++t) {
    s += fires[t][w] ? alpha[t] : 0.0f;
    if (s < reject[t]) return false;
  }
  return true;
}

}  // namespace dtt::learn
