// Template matching over a FeaturePyramid: full search on the coarsest level with linearized
// memories, then refinement level by level down to full resolution.
#pragma once

#include "dtt/model.hpp"
#include "dtt/pyramid.hpp"

#include <memory>
#include <vector>

namespace dtt {

struct MatchOptions {
  float threshold = 80.0f;        // percent, on the full-resolution score
  // Gate on the coarser levels: a speed/recall knob of its own. It does not follow `threshold`,
  // so raising the threshold only drops matches whose final score is below it; lower it with
  // the threshold to find weaker matches.
  float coarse_threshold = 60.0f;
  int max_detections = 0;         // keep the best N after matching (0 = all)
  int threads = 1;                // worker threads (1 = the single-threaded reference)
  std::vector<int> objects;       // object ids to try (empty = all)
};

struct MatchTimings {
  double matching_ms = 0;
};

class Matcher {
 public:
  explicit Matcher(std::shared_ptr<const Model> model);

  const Model& model() const { return *model_; }
  std::shared_ptr<const Model> modelPtr() const { return model_; }

  // All matches above the threshold, best first. Matches never wrap round a border: a template
  // is placed only where it fits inside the image. Throws std::invalid_argument when the
  // pyramid's parameters do not fit the model's.
  std::vector<Match> match(const FeaturePyramid& pyramid, const MatchOptions& options,
                           MatchTimings* timings = nullptr) const;

  // Convenience: builds the pyramid with the model's parameters, then matches.
  std::vector<Match> detect(const cv::Mat& image, const MatchOptions& options) const;

  // Score (percent) of template `t` at level `level` with its origin at (x, y); -1 when it does
  // not fit. Scalar reference used by tests and training.
  static float scoreAt(const TemplateLevel& t, const LevelMaps& level, int x, int y);

 private:
  std::shared_ptr<const Model> model_;
};

}  // namespace dtt
