// Our templates as cv::linemod templates (same features, levels and extents), so that the two
// engines match the very same templates in the benches.
#pragma once

#include "dtt/types.hpp"

#include <opencv2/rgbd/linemod.hpp>

#include <vector>

namespace dtt::bench {

inline std::vector<cv::linemod::Template> toLinemod(const dtt::Template& t) {
  std::vector<cv::linemod::Template> lt(t.levels.size());
  for (size_t l = 0; l < t.levels.size(); ++l) {
    lt[l].width = t.levels[l].width;
    lt[l].height = t.levels[l].height;
    lt[l].pyramid_level = static_cast<int>(l);
    for (const dtt::Feature& f : t.levels[l].features) lt[l].features.emplace_back(f.x, f.y, f.label);
  }
  return lt;
}

}  // namespace dtt::bench
