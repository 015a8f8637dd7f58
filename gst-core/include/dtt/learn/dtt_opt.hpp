// DTT-OPT for one object (Rios-Cabrera & Tuytelaars 2013, section 4.2): its templates clustered,
// per cluster a boosted classifier of template weak classifiers, turned into a cascade by
// Multiple Instance Pruning, on the coarsest pyramid level where the matcher runs it.
#pragma once

#include "dtt/learn/boost.hpp"
#include "dtt/learn/cluster.hpp"
#include "dtt/learn/negatives.hpp"
#include "dtt/model.hpp"

#include <functional>
#include <string>

namespace dtt::learn {

// A training view of one template as the coarsest level sees it: its spread bitmask around the
// object and where the object's anchor lies in it (that level's pixels).
struct PositiveView {
  int template_id = -1;
  cv::Mat spread;  // CV_8U
  cv::Point2f anchor;
};

// From the view the template was learnt from (BGR or grey), its level-0 origin in it.
PositiveView positiveFromImage(const Template& t, const cv::Mat& image, cv::Point origin0, const Params& params);
// Without the view (a model upgraded after the fact): the template's own coarsest features spread.
// Weaker: it knows only the template's features, not the rest of the object's edges.
PositiveView positiveFromTemplate(const Template& t, const Params& params);

struct DttOptOptions {
  ClusterOptions cluster;
  BoostOptions boost;
  // Each positive gives bags at these grid phases (0 and +-T/2 a side: where the object may fall
  // between grid cells), each bag the cells within +-bag_cells of the nearest.
  int bag_cells = 1;
  int negatives = 10000;  // pool windows to train and prune on (at most the pool's)
  // Share of the training bags the full classifier accepts (MIP then keeps every one of them):
  // 1 = all; lower drops the hardest views' bags for higher rejection thresholds.
  double bag_acceptance = 1.0;
  // Bootstrapping (Viola-Jones): train, then add the grid windows of the pool's images that the
  // cascade lets through as negatives and train again.
  bool bootstrap = false;
};

struct CascadeStats {
  int templates = 0, clusters = 0, positives = 0;
  double cluster_ms = 0, boost_ms = 0, total_ms = 0;  // wall time
  double mean_stages = 0;
  // Share of the pool's windows still alive after stage i (mean over clusters with that stage),
  // and after the whole cascade.
  std::vector<double> negatives_alive;
  double negatives_passed = 0;
  int positive_bags_lost = 0;  // training bags the cascade rejects (0 by construction)
};

using CascadeProgress = std::function<void(const std::string& stage, int done, int total)>;

// Cascades for the templates of `object_id`. `positives` give the views (at least one per
// template to be clustered; templates without one get positiveFromTemplate). The pool must have
// the model's levels and spreading. Throws std::invalid_argument otherwise.
std::vector<Cascade> buildCascades(const Model& model, int object_id, const std::vector<PositiveView>& positives,
                                   const NegativePool& pool, const DttOptOptions& options = DttOptOptions(),
                                   CascadeStats* stats = nullptr, const CascadeProgress& progress = nullptr);

// Replaces the model's cascades of `object_id` with `cascades`.
void setCascades(Model& model, int object_id, std::vector<Cascade> cascades);

}  // namespace dtt::learn
