// Test images with exact ground truth, made from real training pictures: similarity warps of a
// part (sub-pixel shifts, angles and scales off the template grid) and piles of parts pasted on
// an empty background (the synthetic composites of Ammirato 2019), for refinement and NMS.
#pragma once

#include "dtt/shape.hpp"

#include <cstdint>
#include <vector>

namespace dtt::eval {

// The frame of `size` showing `image` warped so that the point `origin + p` of `image` lands at
// truth.apply(p): the shape coordinates of a model learnt from `image` map to the frame by
// `truth` exactly. Bicubic, borders replicated.
cv::Mat warpPart(const cv::Mat& image, cv::Point2f origin, const Similarity2D& truth, cv::Size size);

// Gaussian noise of `sigma` grey levels added to an 8-bit image (fixed seed).
cv::Mat addNoise(const cv::Mat& image, double sigma, uint64_t seed);

// The empty table under a set of frames of dark parts on it: per pixel the median over the
// frames where no part covers it (darker than 0.75 of the local table, grown by 7 px); what no
// frame shows is inpainted. Throws std::invalid_argument without frames or on mixed sizes.
cv::Mat emptyBackground(const std::vector<cv::Mat>& frames);

struct PileOptions {
  int parts = 15;                 // parts tried; fewer land when the overlap rule refuses
  float min_scale = 0.85f, max_scale = 1.15f;
  float max_occlusion = 0.3f;     // of each part's area that later parts may cover
  float light_min = 0.8f, light_max = 1.15f;  // global gain, then a left-right ramp of +-10 %
  double blur_sigma = 0.7;        // Gaussian over the composite (0 = none)
  double noise_sigma = 3.0;       // grey levels
  uint64_t seed = 1;
  int tries = 400;                // placements tried in all
};

struct PilePart {
  Similarity2D placement;          // shape coordinates -> frame
  cv::RotatedRect rbox;            // the shape's rotated box at the placement
  float visible = 1;               // fraction of the part not covered by later parts
};

struct Pile {
  cv::Mat image;                   // BGR, the background's size
  std::vector<PilePart> parts;
};

// Pastes copies of the part (`image` under `mask`, shape coordinates about `shape.origin`) on
// `background` at random positions (fully inside), angles and scales, each later one on top,
// so that no part loses more than max_occlusion of its area.
Pile makePile(const cv::Mat& image, const cv::Mat& mask, const ObjectShape& shape, const cv::Mat& background,
              const PileOptions& options);

}  // namespace dtt::eval
