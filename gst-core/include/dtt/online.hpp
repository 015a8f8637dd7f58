// Online learning (DTT paper, section 5): an object shown to the camera becomes templates while
// it is shown. Each frame's view of the object is a candidate template, kept only when it differs
// by at least `min_difference` percent from every template the object already has, so a still
// object costs nothing and every new aspect adds one. dttlearn runs this per frame.
#pragma once

#include "dtt/learn/dtt_opt.hpp"
#include "dtt/learn/dtt_train.hpp"
#include "dtt/model.hpp"
#include "dtt/train.hpp"

#include <memory>
#include <string>

namespace dtt {

struct OnlineOptions {
  FeatureParams features;       // features a template keeps (with DTT: after its selection)
  float min_difference = 6.0f;  // percent
  int max_templates = 0;        // per object, 0 = no limit
  // Comparisons place a kept template on the new view by their box centres, then search this
  // many pixels each way: the regions of a tracker or a regions file wobble by a few pixels.
  int search = 4;
  int min_side = 12;            // regions with a shorter side (pixels) are not learnt from
  int dtt_candidates = 2;       // with DTT: candidate features per kept one
  // Keep each new template's coarsest-level view (learn::positiveFromImage) for building the
  // object's cascades later (learn::buildCascades).
  bool keep_views = false;
};

struct OnlineStep {
  enum Outcome { Kept, Similar, Weak, Full, NoRegion };
  Outcome outcome = NoRegion;
  float difference = 100;  // percent from the closest kept template (100 when there is none)
  int template_id = -1;    // the new template (Kept)
  int templates = 0;       // the object's templates afterwards
  double ms = 0;           // time of this step
};
const char* outcomeName(OnlineStep::Outcome o);

class OnlineLearner {
 public:
  // Learns `object` into a copy of `model` (its other objects stay as they are; the object is
  // created when missing, and its templates so far count as kept). With `dtt`, each new
  // template's features are chosen by DTT against the refiner's pool, which must fit the model's
  // parameters (std::invalid_argument otherwise).
  OnlineLearner(Model model, const std::string& object, const OnlineOptions& options,
                std::shared_ptr<learn::TemplateRefiner> dtt = nullptr);

  // One frame: `image` (BGR or grey) and the object's `mask` in it (8-bit, non-zero = object).
  // `frame` becomes the template's view id. Never throws on odd input: an empty or too small
  // region gives NoRegion, one with too few edges Weak.
  OnlineStep learn(const cv::Mat& image, const cv::Mat& mask, int frame = 0);

  const Model& model() const { return model_; }
  // For changes that keep the templates (new cascades, calibration); never remove templates.
  Model& editModel() { return model_; }
  // The coarsest-level views of the templates learnt here (keep_views), in learning order.
  const std::vector<learn::PositiveView>& views() const { return views_; }
  int objectId() const { return object_id_; }
  int templates() const { return static_cast<int>(kept_.size()); }
  const OnlineOptions& options() const { return options_; }
  void setMinDifference(float percent) { options_.min_difference = percent; }
  void setMaxTemplates(int n) { options_.max_templates = n; }

 private:
  Model model_;
  int object_id_ = -1;
  OnlineOptions options_;
  std::shared_ptr<learn::TemplateRefiner> dtt_;
  std::vector<int> kept_;  // template ids of the object
  std::vector<learn::PositiveView> views_;
};

// Removes every template of `object_id` (the object itself stays), with its cascades,
// calibration entries and shapes; the other templates are renumbered. Returns how many went.
int removeObjectTemplates(Model& model, int object_id);

}  // namespace dtt
