// DTT over a model's object: every template's features re-weighed against its neighbours and the
// clutter of a negative pool (learn/feature_svm.hpp), level by level.
#pragma once

#include "dtt/learn/feature_svm.hpp"
#include "dtt/learn/feature_tuning.hpp"
#include "dtt/learn/view_positives.hpp"
#include "dtt/model.hpp"

#include <functional>

namespace dtt::learn {

struct DttOptions {
  int neighbours = 5;            // P: positives beside the template itself
  float min_similarity = 90.0f;  // percent of the template's features a neighbour must have
  // Only templates this close are compared for neighbourhood: the angle between their poses
  // (posed templates) or between their in-plane rotations, and their scale ratio.
  float max_view_angle = 20.0f;  // degrees
  float max_scale_ratio = 1.2f;
  int keep = 0;                  // R per level (0 = the level's own count: drop only what the SVM weighs <= 0)
  FeatureSvmOptions svm;
  // DTT-OPT's feature tuning: with `keep` set, the SVM ranks R + tuning.r features and each level
  // keeps as few of them (down to R - r) as its error on the pool allows (learn/feature_tuning.hpp).
  bool tune = false;
  TuningOptions tuning;
};

struct DttStats {
  int templates = 0;
  double total_ms = 0;               // wall time of the whole pass
  double ms_per_template = 0;        // its CPU time per template (one thread's worth)
  int features_before = 0, features_after = 0;  // level 0, summed over the templates
  double fill_before = 0, fill_after = 0;       // level 0: mean share of features clutter fills
  double mean_positives = 0;         // per template, the template itself included
};

using DttProgress = std::function<void(int done, int total)>;

// Refines one template in place from its positives per level (viewPositives, andTemplates of
// neighbours, or both; the template itself always counts). A level too large for every pool
// window keeps the R features that score best on the positives; one whose selection would keep
// fewer than 8 features stays as it is. Returns the level-0 SVM selection (empty `kept` when
// level 0 had none).
FeatureSvmResult dttRefineTemplate(Template& t, const std::vector<std::vector<std::vector<uint8_t>>>& positives,
                                   const NegativePool& pool, const Params& params, const DttOptions& options);

// Refines the templates of `object_id` in place, with their ANDed neighbours as positives. The pool must have the model's pyramid levels
// and spreading. Throws std::invalid_argument otherwise.
DttStats dttRefine(Model& model, int object_id, const NegativePool& pool, const DttOptions& options = DttOptions(),
                   const DttProgress& progress = nullptr);

// DTT for templates learnt one view at a time (dtt-train --method dtt from images and meshes,
// dttlearn method=dtt): positives from the template's own view (viewPositives, pasted on the
// backgrounds) against the pool's clutter.
struct TemplateRefiner {
  NegativePool pool;
  std::vector<cv::Mat> backgrounds;  // BGR; may be empty
  DttOptions options;
  Params params;
  JitterOptions jitter;
  // Totals over the calls.
  double ms = 0;
  int refined = 0, seen = 0;

  // Refines `t`, learnt from `view` (its object's `mask`, the template's level-0 `origin0` in it).
  // False when the SVM kept no selection (the template stays as it was).
  bool refine(Template& t, const cv::Mat& view, const cv::Mat& mask, cv::Point origin0);
};

// The colour images among `sources` (files and folders, as listNegativeSources), to paste
// positives on; unreadable files are skipped.
std::vector<cv::Mat> loadBackgrounds(const std::vector<std::string>& sources);

}  // namespace dtt::learn
