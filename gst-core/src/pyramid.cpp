#include "dtt/pyramid.hpp"

#include "dtt/color.hpp"
#include "dtt/gradient.hpp"
#include "dtt/simd.hpp"
#include "scratch_store.hpp"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace dtt {
namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

namespace {

// Points `maps[o]` at consecutive planes of one block, `plane` bytes apart, each `rows` x `cols`
// and continuous, with at least kResponsePadding readable bytes after it. Reuses the block when
// it still fits.
void planesOf(std::array<cv::Mat, kNumOrientations>& maps, int rows, int cols, size_t plane) {
  const size_t bytes = static_cast<size_t>(rows) * cols;
  bool fits = true;
  for (int o = 0; o < kNumOrientations && fits; ++o)
    fits = maps[o].rows == rows && maps[o].cols == cols && maps[o].type() == CV_8U && maps[o].isContinuous() &&
           maps[o].data == maps[0].data + o * plane && maps[o].datalimit - maps[o].data >=
           static_cast<std::ptrdiff_t>(bytes + kResponsePadding);
  if (fits) return;
  cv::Mat block(1, static_cast<int>(plane * kNumOrientations), CV_8U, cv::Scalar(0));
  for (int o = 0; o < kNumOrientations; ++o)
    maps[o] = block.colRange(static_cast<int>(o * plane), static_cast<int>(o * plane + bytes)).reshape(1, rows);
}

size_t planeBytes(size_t bytes) { return (bytes + kResponsePadding + 63) & ~static_cast<size_t>(63); }

// `block` grown (zeroed, a quarter more: sizes vary frame to frame) when it holds fewer than
// `bytes` bytes.
void reserveBlock(cv::Mat& block, size_t bytes) {
  if (!block.empty() && static_cast<size_t>(block.cols) >= bytes) return;
  block = cv::Mat(1, static_cast<int>(bytes + bytes / 4), CV_8U, cv::Scalar(0));
}
// A continuous `rows` x `cols` CV_8U view of `block` at byte `offset`, with `pad` zeroed bytes
// after it (the block holds them).
cv::Mat viewOf(const cv::Mat& block, size_t offset, int rows, int cols, size_t pad) {
  const size_t n = static_cast<size_t>(rows) * cols;
  std::memset(block.data + offset + n, 0, pad);
  return block.colRange(static_cast<int>(offset), static_cast<int>(offset + n)).reshape(1, rows);
}

}  // namespace

void computeResponseMaps(const cv::Mat& spread_map, std::array<cv::Mat, kNumOrientations>& response) {
  CV_Assert(spread_map.type() == CV_8U);
  cv::Mat src = spread_map.isContinuous() ? spread_map : spread_map.clone();
  // One block for all orientations: the pixel search addresses every map from one base.
  planesOf(response, src.rows, src.cols, planeBytes(src.total()));
  uint8_t* out[kNumOrientations];
  for (int o = 0; o < kNumOrientations; ++o) out[o] = response[o].ptr<uint8_t>();
  simd::kernels().responses(src.ptr<uint8_t>(), src.total(), out);
}

void linearize(const cv::Mat& spread_map, int T, LevelMaps& level, bool responses) {
  CV_Assert(spread_map.type() == CV_8U && T >= 1);
  const int w = spread_map.cols, h = spread_map.rows;
  level.grid_w = (w + T - 1) / T;
  level.grid_h = (h + T - 1) / T;
  const int gw = level.grid_w;
  const int stride = gw * (level.grid_h + 1);  // one zero row past the end
  // The response lookup is per pixel, so it commutes with the gather: gather the spread bitmask
  // into the linearized layout once, then look the responses up over the whole block (a bitmask
  // of 0 answers 0, so the padding stays zero). Eight times fewer bytes gathered than
  // gathering each orientation's responses.
  const size_t n = static_cast<size_t>(T) * T * stride;
  reserveBlock(level.linear_spread_block, n + kResponsePadding);
  cv::Mat& ls = level.linear_spread;
  ls = viewOf(level.linear_spread_block, 0, T * T, stride, kResponsePadding);
  uint8_t* gathered = ls.data;
  for (int dy = 0; dy < T; ++dy)
    for (int dx = 0; dx < T; ++dx) {
      uint8_t* dst = gathered + static_cast<size_t>(dy * T + dx) * stride;
      const int inside = dx < w ? (w - dx + T - 1) / T : 0;  // grid columns with x < w
      for (int gy = 0; gy < level.grid_h; ++gy) {
        const int y = gy * T + dy;
        uint8_t* row = dst + static_cast<size_t>(gy) * gw;
        if (y >= h) {
          std::memset(row, 0, gw);
          continue;
        }
        const uint8_t* src = spread_map.ptr<uint8_t>(y) + dx;
        for (int gx = 0; gx < inside; ++gx) row[gx] = src[gx * T];
        std::memset(row + inside, 0, gw - inside);
      }
      std::memset(dst + static_cast<size_t>(level.grid_h) * gw, 0, gw);  // the pad row
    }
  if (!responses) {
    for (cv::Mat& m : level.linear) m.release();
    return;
  }
  const size_t plane = planeBytes(n);
  reserveBlock(level.linear_block, plane * kNumOrientations);
  for (int o = 0; o < kNumOrientations; ++o)
    level.linear[o] = viewOf(level.linear_block, o * plane, T * T, stride, plane - n);
  uint8_t* out[kNumOrientations];
  for (int o = 0; o < kNumOrientations; ++o) out[o] = level.linear[o].ptr<uint8_t>();
  simd::kernels().responses(gathered, n, out);
}

namespace {

// `color`: the BGR image to take the colour map from (empty = none).
void fillPyramid(const cv::Mat& image, const Params& params, const cv::Mat& color, FeaturePyramid& pyr,
                 PyramidTimings* timings) {
  const std::string err = params.validate();
  if (!err.empty()) throw std::invalid_argument(err);
  if (image.empty() || image.cols < 1 || image.rows < 1) throw std::invalid_argument("empty image");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("image must be 8-bit GRAY or BGR");
  if (!color.empty() && (color.type() != CV_8UC3 || color.size() != image.size()))
    throw std::invalid_argument("the colour image must be 8-bit BGR of the image's size");

  pyr.params = params;
  pyr.levels.resize(params.levels());
  PyramidTimings t;
  cv::Mat img = image;
  thread_local std::vector<uint8_t> down_store[2];  // pyrDown's levels, alternately
  for (int l = 0; l < params.levels(); ++l) {
    if (l > 0) {
      cv::Mat down = viewInStore(down_store[l % 2], cv::Size((img.cols + 1) / 2, (img.rows + 1) / 2), img.type());
      cv::pyrDown(img, down, down.size());
      img = down;
    }
    LevelMaps& lev = pyr.levels[l];
    lev.T = params.T[l];
    lev.size = img.size();
    auto t0 = std::chrono::steady_clock::now();
    reserveBlock(lev.quantized_block, img.total());
    lev.quantized = viewOf(lev.quantized_block, 0, img.rows, img.cols, 0);
    quantizedOrientations(img, params.blur_ksize, params.weak_threshold, params.vote_min,
                          lev.quantized);
    t.gradients_ms += msSince(t0);
    t0 = std::chrono::steady_clock::now();
    cv::Mat& spread_map = lev.spread;
    // Padded, so that window kernels read 16 bytes from any pixel (spread() keeps the buffer).
    reserveBlock(lev.spread_block, img.total() + kResponsePadding);
    spread_map = viewOf(lev.spread_block, 0, img.rows, img.cols, kResponsePadding);
    spread(lev.quantized, lev.T, spread_map);
    for (cv::Mat& r : lev.response) r.release();  // the pixel search reads the bitmask too
    // Level 0 of a deeper pyramid is searched only in windows, from its spread bitmask (see
    // LevelMaps::linear): its eight response memories, eight bytes a pixel, would not stay in cache.
    linearize(spread_map, lev.T, lev, l > 0 || params.levels() == 1);
    t.response_ms += msSince(t0);
  }
  pyr.color_map.release();
  if (!color.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    pyr.color_map = colorMap(color);
    t.color_ms = msSince(t0);
  }
  if (timings) *timings = t;
}

}  // namespace

std::shared_ptr<const FeaturePyramid> buildPyramid(const cv::Mat& image, const Params& params,
                                                   PyramidTimings* timings, bool color_map) {
  auto pyr = std::make_shared<FeaturePyramid>();
  fillPyramid(image, params, color_map && image.channels() == 3 ? image : cv::Mat(), *pyr, timings);
  return pyr;
}

PyramidBuilder::PyramidBuilder(Params params) : params_(std::move(params)) {
  const std::string err = params_.validate();
  if (!err.empty()) throw std::invalid_argument(err);
}

std::shared_ptr<const FeaturePyramid> PyramidBuilder::build(const cv::Mat& image, PyramidTimings* timings,
                                                            const cv::Mat& color, const cv::Rect& area) {
  // use_count 1 means only this builder still holds a pyramid, so it can be refilled.
  constexpr size_t kPoolSize = 4;
  std::shared_ptr<FeaturePyramid> pyr;
  for (const auto& p : pool_)
    if (p.use_count() == 1) { pyr = p; break; }
  if (!pyr) {
    pyr = std::make_shared<FeaturePyramid>();
    if (pool_.size() < kPoolSize) pool_.push_back(pyr);
  }
  const cv::Mat& source = !color.empty() ? color : color_maps_ && image.channels() == 3 ? image : cv::Mat();
  const cv::Rect part = area.empty() ? cv::Rect() : area & cv::Rect(cv::Point(), image.size());
  if (part.empty() || part.size() == image.size()) {
    fillPyramid(image, params_, source, *pyr, timings);
    pyr->origin = cv::Point();
  } else {
    if (!source.empty() && source.size() != image.size())  // before cutting, as fillPyramid would
      throw std::invalid_argument("the colour image must be 8-bit BGR of the image's size");
    // A copy: OpenCV's Gaussian blur of a view into a larger image rounds differently from its
    // blur of a continuous one (up to 7 grey levels), which would move matches off the whole
    // frame's.
    thread_local std::vector<uint8_t> store;
    cv::Mat copy = viewInStore(store, part.size(), image.type());
    image(part).copyTo(copy);
    fillPyramid(copy, params_, source.empty() ? cv::Mat() : source(part), *pyr, timings);
    pyr->origin = part.tl();
  }
  return pyr;
}

}  // namespace dtt
