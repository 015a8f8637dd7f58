// Positives for DTT from a template's own training view: the view warped a little (rotation,
// scale, shift), with noise and, when backgrounds are given, pasted on them, then scored by the
// template as matching would. These tell the SVM which features survive on the object; the
// ANDed neighbours alone do not (docs/DTT.md).
#pragma once

#include "dtt/params.hpp"
#include "dtt/types.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace dtt::learn {

struct JitterOptions {
  int samples = 8;
  float max_rotation = 4.0f;   // degrees, about the template's anchor
  float max_scale = 0.04f;     // relative
  float max_shift = 1.0f;      // pixels
  float noise = 4.0f;          // Gaussian sigma, grey levels
  uint32_t seed = 1;
};

// Per pyramid level, per sample, the graded responses (0..4) of the template's features at the
// best placement within +-T of where the template sits. `view` is the BGR (or grey) training
// image, `mask` the object's silhouette in it (for pasting; may be empty), `origin0` the
// template's level-0 origin in it. `backgrounds` (optional, BGR) are pasted under the object,
// a random crop each sample.
std::vector<std::vector<std::vector<uint8_t>>> viewPositives(const Template& t, const cv::Mat& view,
                                                             const cv::Mat& mask, cv::Point origin0,
                                                             const Params& params,
                                                             const std::vector<cv::Mat>& backgrounds = {},
                                                             const JitterOptions& options = JitterOptions());

}  // namespace dtt::learn
