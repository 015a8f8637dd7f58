#include "linemod_engine.hpp"

#include <opencv2/imgproc.hpp>

namespace lmo {

LinemodEngine::LinemodEngine() : detector_(cv::linemod::getDefaultLINE()) {}

bool LinemodEngine::addView(const dtt::TrainingView& v, int object_id, const std::string& name) {
  cv::Rect features_box;
  const int tid = detector_->addTemplate({v.image.colour}, name, v.image.mask, &features_box);
  if (tid < 0) return false;
  // linemod reports a match at the top-left of its features' box: that is the template origin.
  const cv::Rect bbox = cv::boundingRect(v.image.mask);
  dtt::Template t;
  t.object_id = object_id;
  t.view_id = v.view.viewpoint;
  t.rotation = static_cast<float>(v.view.inplane);
  t.box = cv::Rect(bbox.tl() - features_box.tl(), bbox.size());
  t.pose = v.view.pose;
  t.anchor = cv::Point2f(static_cast<float>(v.projection.x - features_box.x),
                         static_cast<float>(v.projection.y - features_box.y));
  ids_[{name, tid}] = model_.addTemplate(std::move(t));
  objects_[name] = object_id;
  return true;
}

std::vector<dtt::Match> LinemodEngine::match(const cv::Mat& image, float threshold) const {
  std::vector<cv::linemod::Match> raw;
  detector_->match({image}, threshold, raw);
  std::vector<dtt::Match> out;
  out.reserve(raw.size());
  for (const cv::linemod::Match& r : raw) {
    const auto it = ids_.find({r.class_id, r.template_id});
    if (it == ids_.end()) continue;
    const dtt::Template& t = model_.templates[it->second];
    dtt::Match m;
    m.x = r.x;
    m.y = r.y;
    m.score = r.similarity;
    m.template_id = it->second;
    m.object_id = t.object_id;
    m.box = cv::Rect(r.x + t.box.x, r.y + t.box.y, t.box.width, t.box.height);
    out.push_back(m);
  }
  return out;
}

}  // namespace lmo
