// DTT-OPT step 3: a boosted classifier turned into a cascade by Multiple Instance Pruning (Zhang &
// Viola, NIPS 2007). A bag is all the windows that match one training positive; after stage t a
// window is rejected below the minimum over bags of the best partial score among the bag's
// surviving windows, so every positive the full classifier accepts survives.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dtt::learn {

// `fires[t][w]`: whether stage t's weak classifier fires on window w; `alpha[t]` its weight.
// `bags`: window indices per training positive. `final_threshold`: the full classifier accepts a
// window whose total is at least it; NaN = the largest value that still accepts every bag.
// Returns the rejection threshold after each stage (nondecreasing).
std::vector<float> mipThresholds(const std::vector<std::vector<uint8_t>>& fires, const std::vector<float>& alpha,
                                 const std::vector<std::vector<int>>& bags, float final_threshold);

// Whether window w survives the cascade with those rejection thresholds.
bool passesCascade(const std::vector<std::vector<uint8_t>>& fires, const std::vector<float>& alpha,
                   const std::vector<float>& reject, size_t w);

}  // namespace dtt::learn
