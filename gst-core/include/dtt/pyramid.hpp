// Per-frame preprocessing: the orientation pyramid, its spread bitmasks and linearized memories.
#pragma once

#include "dtt/params.hpp"
#include "dtt/types.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <memory>

namespace dtt {

// Bytes readable past the end of every spread map, linearized memory and response map.
constexpr int kResponsePadding = 32;

// Everything one pyramid level of one frame provides to the matcher.
struct LevelMaps {
  int T = 1;
  cv::Size size;                          // image size at this level
  cv::Mat quantized;                      // CV_8U orientation bitmask
  // CV_8U bitmask OR-ed over TxT; continuous, with kResponsePadding readable bytes after.
  cv::Mat spread;
  // Optional unlinearized response maps (computeResponseMaps), CV_8U, one per orientation:
  // training fills them; buildPyramid leaves them empty, since the matcher looks responses up
  // from `spread` and `linear_spread` where it has no response memories.
  std::array<cv::Mat, kNumOrientations> response;
  // Linearized memories: per orientation a continuous CV_8U matrix with T*T rows
  // (row = dy*T+dx) of grid_w*(grid_h+1) entries; the extra grid row is zero padding, and
  // kResponsePadding bytes after the matrix are readable. Empty on level 0 of a pyramid of more
  // than one level: the matcher reads `linear_spread` there.
  std::array<cv::Mat, kNumOrientations> linear;
  // The spread bitmask in the same layout (one continuous CV_8U matrix of T*T rows, padded
  // alike), on every level.
  cv::Mat linear_spread;
  int grid_w = 0;                         // ceil(width / T)
  int grid_h = 0;                         // ceil(height / T)
  // The blocks `quantized`, `spread`, `linear_spread` and `linear` live in. A pyramid refilled
  // for a frame of another size (a part of a frame) reuses them when they are large enough.
  cv::Mat quantized_block, spread_block, linear_spread_block, linear_block;

  const uint8_t* linearRow(int label, int dx, int dy) const {
    return linear[label].ptr<uint8_t>(dy * T + dx);
  }
  const uint8_t* linearSpreadRow(int dx, int dy) const { return linear_spread.ptr<uint8_t>(dy * T + dx); }
};

// The preprocessed frame. Immutable once built, so it can be shared between matchers.
struct FeaturePyramid {
  Params params;                  // parameters it was built with
  std::vector<LevelMaps> levels;  // level 0 is full resolution
  // Colour classes of the frame (dtt/color.hpp, colorMap) for the colour check; empty unless
  // asked for and the frame has colour.
  cv::Mat color_map;
  // Where level 0's pixel (0, 0) lies in the frame: a pyramid of part of a frame (PyramidBuilder::
  // build's `area`) is matched in the frame's coordinates.
  cv::Point origin;
  cv::Size size() const { return levels.empty() ? cv::Size() : levels[0].size; }
};

struct PyramidTimings {
  double gradients_ms = 0;  // blur, Sobel, quantization, vote
  double response_ms = 0;   // spreading, linearization, response memories
  double color_ms = 0;      // colour map (only when asked for)
};

// Builds the pyramid from an 8-bit GRAY or BGR image of any size (at least 1x1), with the colour
// map too when `color_map` is set and the image is BGR, with its origin at (0, 0). Throws std::invalid_argument on an empty
// image or unsupported type.
std::shared_ptr<const FeaturePyramid> buildPyramid(const cv::Mat& image, const Params& params,
                                                   PyramidTimings* timings = nullptr, bool color_map = false);

// Builds pyramids frame after frame, reusing the buffers of earlier pyramids once nobody holds
// them any more (fresh buffers every frame cost page faults that outweigh the arithmetic). It
// keeps a few, so frames in flight in a pipeline's queues do not defeat the reuse. One builder
// per thread: build() is not reentrant.
class PyramidBuilder {
 public:
  explicit PyramidBuilder(Params params = Params());
  const Params& params() const { return params_; }
  // Also build the colour map of BGR frames (for MatchOptions::color_check); off by default.
  void setColorMaps(bool on) { color_maps_ = on; }
  bool colorMaps() const { return color_maps_; }
  // The colour map comes from `color` when given (8-bit BGR of the image's size: for frames whose
  // analysed image is not BGR, such as the luma plane of YUV), else from `image` itself when
  // colour maps are on and it is BGR. `area` (empty = the whole image) builds the pyramid of that
  // part of the image only (cut to the image), with its origin there: matching in regions needs
  // no more than their searchArea (dtt/matcher.hpp).
  std::shared_ptr<const FeaturePyramid> build(const cv::Mat& image, PyramidTimings* timings = nullptr,
                                              const cv::Mat& color = cv::Mat(), const cv::Rect& area = cv::Rect());

 private:
  Params params_;
  bool color_maps_ = false;
  std::vector<std::shared_ptr<FeaturePyramid>> pool_;
};

// Response maps of one level from its spread bitmask (exposed for tests and training).
void computeResponseMaps(const cv::Mat& spread, std::array<cv::Mat, kNumOrientations>& response);
// The linearized memories of a level (see LevelMaps::linear) from its spread bitmask: always
// `linear_spread`, and `linear` when `responses` is set (else it is released).
void linearize(const cv::Mat& spread, int T, LevelMaps& level, bool responses = true);

}  // namespace dtt
