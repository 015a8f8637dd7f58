// OpenCV contrib's cv::linemod (LINE-2D) fed with the very same rendered views as our engine, its
// matches turned into dtt::Match so both engines share NMS, JSON output and scoring.
#pragma once

#include "dtt/mesh_train.hpp"
#include "dtt/model.hpp"

#include <opencv2/rgbd/linemod.hpp>

#include <map>
#include <string>
#include <vector>

namespace lmo {

class LinemodEngine {
 public:
  LinemodEngine();
  // Adds a rendered view of `object_id` (named `name`); returns false when linemod rejects it.
  bool addView(const dtt::TrainingView& v, int object_id, const std::string& name);
  // Matches every class on `image`; similarity in percent, as ours.
  std::vector<dtt::Match> match(const cv::Mat& image, float threshold) const;
  // Boxes, poses and anchors of the linemod templates in dtt form (no features), for poses and JSON.
  const dtt::Model& model() const { return model_; }
  dtt::Model& model() { return model_; }
  int templates() const { return static_cast<int>(model_.templates.size()); }

 private:
  cv::Ptr<cv::linemod::Detector> detector_;
  dtt::Model model_;
  std::map<std::pair<std::string, int>, int> ids_;  // (class, linemod template id) -> model_ template
  std::map<std::string, int> objects_;
};

}  // namespace lmo
