#include "dtt/online.hpp"

#include "dtt/matcher.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace dtt {

const char* outcomeName(OnlineStep::Outcome o) {
  switch (o) {
    case OnlineStep::Kept: return "kept";
    case OnlineStep::Similar: return "similar";
    case OnlineStep::Weak: return "weak";
    case OnlineStep::Full: return "full";
    case OnlineStep::NoRegion: return "no-region";
  }
  return "?";
}

OnlineLearner::OnlineLearner(Model model, const std::string& object, const OnlineOptions& options,
                             std::shared_ptr<learn::TemplateRefiner> dtt)
    : model_(std::move(model)), options_(options), dtt_(std::move(dtt)) {
  if (object.empty()) throw std::invalid_argument("the object needs a name");
  const std::string perr = model_.params.validate();
  if (!perr.empty()) throw std::invalid_argument(perr);
  if (dtt_) {
    learn::requirePoolFor(dtt_->pool, model_.params, model_.params.levels(), "online DTT learning");
    dtt_->params = model_.params;
    dtt_->options.keep = options_.features.num_features;
  }
  object_id_ = model_.addObject(object, "online");
  for (const Template& t : model_.templates)
    if (t.object_id == object_id_) kept_.push_back(t.id);
}

namespace {

cv::Point2f boxCentre(const cv::Rect& b) { return {b.x + b.width * 0.5f, b.y + b.height * 0.5f}; }

// Similarity (percent) of kept template `k` on the new view's level-0 maps: centred on the new
// view's box, best over +-search pixels.
float similarity(const Template& k, const ViewTemplate& v, int search) {
  const cv::Point2f at = cv::Point2f(v.origin0) + boxCentre(v.tpl.box) - boxCentre(k.box);
  const int x0 = static_cast<int>(std::lround(at.x)), y0 = static_cast<int>(std::lround(at.y));
  float best = 0;
  for (int dy = -search; dy <= search; ++dy)
    for (int dx = -search; dx <= search; ++dx)
      best = std::max(best, Matcher::scoreAt(k.levels[0], v.maps0, x0 + dx, y0 + dy));
  return best;
}

}  // namespace

OnlineStep OnlineLearner::learn(const cv::Mat& image, const cv::Mat& mask_in, int frame) {
  const auto t0 = std::chrono::steady_clock::now();
  OnlineStep step;
  auto finish = [&](OnlineStep::Outcome o) {
    step.outcome = o;
    step.templates = templates();
    step.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return step;
  };
  if (image.empty() || mask_in.empty() || image.size() != mask_in.size() || image.depth() != CV_8U)
    return finish(OnlineStep::NoRegion);
  if (options_.max_templates > 0 && templates() >= options_.max_templates) return finish(OnlineStep::Full);
  cv::Mat mask = mask_in;
  if (mask.type() != CV_8U) {
    if (mask.channels() != 1) cv::cvtColor(mask, mask, cv::COLOR_BGR2GRAY);
    mask.convertTo(mask, CV_8U);
  }
  const cv::Rect box = cv::boundingRect(mask);
  if (std::min(box.width, box.height) < options_.min_side) return finish(OnlineStep::NoRegion);

  // Work on the region's surroundings only (the view builder crops the same way, with a smaller
  // margin): the crop's corner sits on the coarsest level's pixel grid, so the template is the one
  // the whole frame would give.
  const int align = 1 << (model_.params.levels() - 1), margin = 64;
  const int x0 = std::max(0, (box.x - margin) / align * align), y0 = std::max(0, (box.y - margin) / align * align);
  const cv::Rect near(x0, y0, std::min(image.cols, box.br().x + margin) - x0,
                      std::min(image.rows, box.br().y + margin) - y0);
  const cv::Mat img = image(near), msk = mask(near);

  FeatureParams fp = options_.features;
  if (dtt_) fp.num_features *= std::clamp(options_.dtt_candidates, 1, 8);
  std::optional<ViewTemplate> v = makeViewTemplate(img, msk, model_.params, fp);
  if (!v) return finish(OnlineStep::Weak);

  float best = 0;
  for (int id : kept_) {
    best = std::max(best, similarity(model_.templates[id], *v, options_.search));
    if (best >= 100.0f - options_.min_difference) break;  // already too similar: no need to look further
  }
  step.difference = 100.0f - best;
  if (step.difference < options_.min_difference) return finish(OnlineStep::Similar);

  Template t = std::move(v->tpl);
  t.anchor = v->anchor;
  if (dtt_ || options_.keep_views) {
    const cv::Mat view = img(v->crop), view_mask = msk(v->crop);
    cv::Mat bgr = view;
    if (view.channels() == 1) cv::cvtColor(view, bgr, cv::COLOR_GRAY2BGR);
    else if (view.channels() == 4) cv::cvtColor(view, bgr, cv::COLOR_BGRA2BGR);
    if (dtt_) dtt_->refine(t, bgr, view_mask, v->origin0);
    if (options_.keep_views) views_.push_back(learn::positiveFromImage(t, bgr, v->origin0, model_.params));
  }
  t.object_id = object_id_;
  t.view_id = frame;
  t.rotation = 0;
  t.scale = 1;
  step.template_id = model_.addTemplate(std::move(t));
  if (options_.keep_views) views_.back().template_id = step.template_id;
  kept_.push_back(step.template_id);
  return finish(OnlineStep::Kept);
}

int removeObjectTemplates(Model& model, int object_id) {
  std::vector<int> new_id(model.templates.size(), -1);
  std::vector<Template> kept;
  std::vector<ScoreCalibration> calibration;
  for (size_t i = 0; i < model.templates.size(); ++i) {
    if (model.templates[i].object_id == object_id) continue;
    new_id[i] = static_cast<int>(kept.size());
    kept.push_back(std::move(model.templates[i]));
    kept.back().id = new_id[i];
    if (!model.calibration.empty()) calibration.push_back(model.calibration[i]);
  }
  const int removed = static_cast<int>(model.templates.size() - kept.size());
  // Shapes of the object go; the others are renumbered.
  std::vector<int> new_shape(model.shapes.size(), -1);
  std::vector<ObjectShape> shapes;
  for (size_t i = 0; i < model.shapes.size(); ++i) {
    if (model.shapes[i].object_id == object_id) continue;
    new_shape[i] = static_cast<int>(shapes.size());
    shapes.push_back(std::move(model.shapes[i]));
  }
  for (Template& t : kept)
    if (t.shape_id >= 0) t.shape_id = t.shape_id < static_cast<int>(new_shape.size()) ? new_shape[t.shape_id] : -1;
  std::vector<Cascade> cascades;
  for (Cascade& c : model.cascades) {
    if (c.object_id == object_id) continue;
    for (int& m : c.members) m = new_id[m];
    for (CascadeStage& s : c.stages) s.template_id = new_id[s.template_id];
    cascades.push_back(std::move(c));
  }
  model.templates = std::move(kept);
  if (!model.calibration.empty()) model.calibration = std::move(calibration);
  model.shapes = std::move(shapes);
  model.cascades = std::move(cascades);
  return removed;
}

}  // namespace dtt
