// Synthetic scenes for the engine tests: a non-symmetric shape drawn at a known pose on clutter.
#pragma once

#include "dtt/model.hpp"
#include "dtt/train.hpp"

#include <opencv2/core.hpp>

#include <string>

namespace dtt::test {

// Where the real data lives: $DTT_DATA, else the build-time default (../shared/data).
std::string dataDir();

// Random clutter: textured grey background with blobs and lines, deterministic in `seed`.
cv::Mat clutter(cv::Size size, unsigned seed, int channels = 3);

// Draws an arrow with a one-sided barb and a hole (no rotational symmetry), about `size` px
// long, rotated by `deg` (counter-clockwise on screen, as cv::getRotationMatrix2D) and scaled
// by `scale` about `centre`. Writes its silhouette to `mask` when given; returns its box.
cv::Rect drawArrow(cv::Mat& image, cv::Point2f centre, float deg, float scale, float size,
                   cv::Mat* mask = nullptr);

// The training view of the arrow: a plain, slightly noisy background with the shape in the middle.
struct TrainView {
  cv::Mat image, mask;
  cv::Rect box;
};
TrainView arrowTrainView(float size);

// A model learnt from the arrow view with the given ranges.
Model arrowModel(float size, const Range& rotations, const Range& scales,
                 const Params& params = Params(), int num_features = 63);

// Absolute difference of two angles in degrees, folded to 0..180.
float angleDistance(float a, float b);

// Whether the match's level-0 template (its feature extent) lies inside an image of `size`.
bool insideImage(const Model& model, const Match& m, cv::Size size);

}  // namespace dtt::test
