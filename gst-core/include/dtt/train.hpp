// Learning templates: feature selection, and training from an image with a mask.
#pragma once

#include "dtt/model.hpp"
#include "dtt/pyramid.hpp"

#include <functional>
#include <optional>
#include <string>

namespace dtt {

struct FeatureParams {
  int num_features = 63;   // features per template at every pyramid level (at most)
  int per_cell = 2;        // at most this many distinct orientations kept per grid cell
};

// Picks features spread over the whole object (DTT paper): the object's box is cut into grid
// cells, each cell contributes its strongest distinct orientations above `min_magnitude`, and
// the cell size grows until at most `num_features` remain. Positions are in image coordinates.
std::vector<Feature> selectFeatures(const cv::Mat& quantized, const cv::Mat& magnitude,
                                    const cv::Mat& mask, float min_magnitude, int num_features,
                                    int per_cell);

// One template from one view (image + mask, 8-bit mask, non-zero = object). Returns nothing
// when the view has too few features (fewer than 8 at some level).
std::optional<Template> makeTemplate(const cv::Mat& image, const cv::Mat& mask,
                                     const Params& params, const FeatureParams& fp);

// One view's template with what comparing it to other views needs: the level-0 maps of the crop
// it was learnt from, the crop (in the image), and the template's origin and anchor (the box
// centre, or the rotation centre in training) relative to the crop.
struct ViewTemplate {
  Template tpl;
  LevelMaps maps0;
  cv::Rect crop;
  cv::Point origin0;
  cv::Point2f anchor;
};
// The same as makeTemplate, keeping the view's maps; the anchor is the mask's box centre.
std::optional<ViewTemplate> makeViewTemplate(const cv::Mat& image, const cv::Mat& mask, const Params& params,
                                             const FeatureParams& fp);

// Values from `min` to `max` (included) in steps of `step` (the tools read "MIN:MAX:STEP").
struct Range {
  float min = 0, max = 0, step = 1;
  std::vector<float> values() const;
};

// Called with each new template, its view (BGR), the object's mask in it and the template's
// level-0 origin there, before the template is kept: e.g. DTT's feature selection
// (learn/dtt_train.hpp), which may change the template's features.
using RefineFn = std::function<void(Template& t, const cv::Mat& view, const cv::Mat& mask, cv::Point origin0)>;

struct TrainOptions {
  FeatureParams features;
  Range rotations{0, 0, 1};     // degrees
  Range scales{1, 1, 1};
  float min_difference = 6.0f;  // percent a new template must differ from kept neighbours
  RefineFn refine;              // optional
};

struct TrainStats {
  int generated = 0;   // views tried
  int kept = 0;        // templates added
  int rejected_similar = 0;
  int rejected_weak = 0;  // too few features
};

using ProgressFn = std::function<void(int done, int total)>;

// Segments an object lying on a uniform background (the border colour); CV_8U 0/255.
cv::Mat autoMask(const cv::Mat& image);

// Learns rotated and scaled views of `image`/`mask` into `model` under object `object_id`.
// Throws std::invalid_argument on empty or mismatched inputs.
TrainStats trainFromImage(Model& model, int object_id, const cv::Mat& image, const cv::Mat& mask,
                          const TrainOptions& options, const ProgressFn& progress = nullptr);

// Similarity (percent) of template a's level-0 features on the maps of a view, best over small
// shifts around origin (x, y). Used to drop near-duplicate templates.
float templateSimilarity(const TemplateLevel& a, const struct LevelMaps& maps, int x, int y);

}  // namespace dtt
