// DTT-OPT cascades (Rios-Cabrera & Tuytelaars 2013, section 4.2): per cluster of one object's
// templates, a boosted classifier of template weak classifiers turned into a cascade with Multiple
// Instance Pruning. The matcher runs it on the coarsest pyramid level, then scores the windows
// that reach its end against the cluster's templates only.
#pragma once

#include "dtt/params.hpp"
#include "dtt/types.hpp"

#include <string>
#include <vector>

namespace dtt {

struct Model;

// One weak classifier: +alpha to the window's partial score when template `template_id` scores at
// least `tau` percent there (coarsest level); after it, a window whose partial score is below
// `reject` is dropped.
struct CascadeStage {
  int template_id = -1;
  float tau = 0;
  float alpha = 0;
  float reject = 0;
};

// A cluster of templates of one object and its cascade. A window is a cell of the coarsest
// level's grid where the object's anchor lies; member t has its origin cell `anchorCells(t)`
// up and left of it.
struct Cascade {
  int object_id = -1;
  std::vector<int> members;          // template ids, all of `object_id`
  std::vector<CascadeStage> stages;  // in order; their templates are members
};

// Where a template's origin cell lies relative to its anchor's cell on the coarsest level:
// round(anchor / 2^L / T_L) cells (the anchor is relative to the level-0 origin).
cv::Point anchorCells(const Template& t, const Params& params);

// Empty when the model's cascades are consistent with its templates; otherwise a sentence naming
// the first cascade and what is wrong with it.
std::string validateCascades(const Model& model);

}  // namespace dtt
