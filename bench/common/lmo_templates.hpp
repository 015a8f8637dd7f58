// Templates cut from LM-O frames at their ground-truth boxes, rotated in-plane until there are
// enough: the template sets of bench-linemod and the cascade scale bench.
#pragma once

#include "lmo_data.hpp"

#include "dtt/model.hpp"

#include <functional>

namespace dtt::bench {

// Every view that became a template: the rotated frame crop it was learnt from and its level-0
// origin there (for DTT-OPT positives).
using CutView = std::function<void(const Template& t, const cv::Mat& view, cv::Point origin0)>;

// Cuts at least `count` templates (63 features, the whole box as mask) from the well-visible
// (>= 50 %), at least 16 px instances of `frames` into `model` (its params as given), one object
// per LM-O id. `view` (optional) sees each kept template's view with the template's final id.
void cutLmoTemplates(Model& model, const std::vector<Frame>& frames, int count, const CutView& view = nullptr);

}  // namespace dtt::bench
