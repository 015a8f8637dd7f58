// DTT, one template at a time (Rios-Cabrera & Tuytelaars 2013, section 4.1): a linear SVM on the
// template ANDed with its nearest neighbours (positives) and with clutter windows (negatives)
// weighs each feature; the features with the largest positive weights are kept. The result is
// still a binary template, so matching it costs what matching any template costs.
#pragma once

#include "dtt/learn/negatives.hpp"
#include "dtt/types.hpp"

#include <vector>

namespace dtt::learn {

struct FeatureSvmOptions {
  int keep = 0;          // R: features to keep (0 = all with a positive weight), at least R/2
  int negatives = 300;   // negative windows per template, sampled from the pool
  double C = 1.0;        // the SVM's cost; positives are weighted up to balance the classes
  int level = 0;         // the pyramid level of the template level (and of the pool) to use
  uint32_t seed = 1;
};

struct FeatureSvmResult {
  std::vector<int> kept;        // indices into the level's features, best first
  std::vector<double> weights;  // per feature of the level
  int positives = 0, negatives = 0;
  // Mean score (0..1) of the negatives on the template, before and after selection.
  double negative_fill_before = 0, negative_fill_after = 0;
};

// The template `level` ANDed with a neighbour, graded as matching scores it: per feature of
// `level` its response (0..4) to the neighbour's features spread over `spread` (that level's T),
// at the shift within +-spread of `offset` (the neighbour's coordinates plus offset give the
// template's) where the sum is largest. `similarity` (optional) gets that sum in percent of the
// most (LINE-2D's similarity of the two templates, equation 1 of the DTT paper).
std::vector<uint8_t> andTemplates(const TemplateLevel& level, const TemplateLevel& other, cv::Point offset, int spread,
                                  float* similarity = nullptr);

// Weighs and selects the features of `level`. `positives` are the template ANDed with its
// neighbours (andTemplates); the template itself always counts as one. Negatives come from the
// pool's windows where the level fits. Throws std::invalid_argument on an empty level or pool.
FeatureSvmResult selectByFeatureSvm(const TemplateLevel& level, const std::vector<std::vector<uint8_t>>& positives,
                                    const NegativePool& pool, const FeatureSvmOptions& options = FeatureSvmOptions());

// `level` with only the features at `kept` (in their original order); the extent stays.
TemplateLevel keepFeatures(const TemplateLevel& level, const std::vector<int>& kept);

}  // namespace dtt::learn
