#include "dtt/pyramid.hpp"

#include "dtt/color.hpp"
#include "dtt/gradient.hpp"
#include "dtt/simd.hpp"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstring>
#include <stdexcept>

namespace dtt {
namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void computeResponseMaps(const cv::Mat& spread_map, std::array<cv::Mat, kNumOrientations>& response) {
  CV_Assert(spread_map.type() == CV_8U);
  cv::Mat src = spread_map.isContinuous() ? spread_map : spread_map.clone();
  uint8_t* out[kNumOrientations];
  // Spare rows after the map let window kernels read 16 bytes from any pixel.
  const int spare = (kResponsePadding + src.cols - 1) / src.cols;
  for (int o = 0; o < kNumOrientations; ++o) {
    cv::Mat& storage = response[o];
    if (storage.rows != src.rows || storage.cols != src.cols || storage.type() != CV_8U || !storage.u ||
        storage.u->size < static_cast<size_t>(src.rows + spare) * src.cols) {
      cv::Mat padded(src.rows + spare, src.cols, CV_8U, cv::Scalar(0));
      storage = padded.rowRange(0, src.rows);
    }
    out[o] = storage.ptr<uint8_t>();
  }
  simd::kernels().responses(src.ptr<uint8_t>(), src.total(), out);
}

void linearize(const std::array<cv::Mat, kNumOrientations>& response, int T, LevelMaps& level) {
  const int w = response[0].cols, h = response[0].rows;
  level.grid_w = (w + T - 1) / T;
  level.grid_h = (h + T - 1) / T;
  const int stride = level.grid_w * (level.grid_h + 1);  // one zero row past the end
  for (int o = 0; o < kNumOrientations; ++o) {
    cv::Mat& lin = level.linear[o];
    // Span sums read up to 16 bytes past a row's last position, so the block gets spare bytes.
    const size_t bytes = static_cast<size_t>(T) * T * stride;
    if (lin.rows != T * T || lin.cols != stride || lin.type() != CV_8U || !lin.isContinuous() ||
        static_cast<size_t>(lin.datalimit - lin.data) < bytes + kResponsePadding) {
      cv::Mat block(1, static_cast<int>(bytes) + kResponsePadding, CV_8U, cv::Scalar(0));
      lin = block.colRange(0, static_cast<int>(bytes)).reshape(1, T * T);
    }
    // Every entry written once: the gathered responses, zeros past the image and in the pad row.
    const int gw = level.grid_w;
    for (int dy = 0; dy < T; ++dy)
      for (int dx = 0; dx < T; ++dx) {
        uint8_t* dst = lin.ptr<uint8_t>(dy * T + dx);
        const int inside = dx < w ? (w - dx + T - 1) / T : 0;  // grid columns with x < w
        for (int gy = 0; gy < level.grid_h; ++gy) {
          const int y = gy * T + dy;
          uint8_t* row = dst + gy * gw;
          if (y >= h) {
            std::memset(row, 0, gw);
            continue;
          }
          const uint8_t* src = response[o].ptr<uint8_t>(y) + dx;
          for (int gx = 0; gx < inside; ++gx) row[gx] = src[gx * T];
          std::memset(row + inside, 0, gw - inside);
        }
        std::memset(dst + level.grid_h * gw, 0, gw);  // the pad row
      }
  }
}

namespace {

void fillPyramid(const cv::Mat& image, const Params& params, bool color_map, FeaturePyramid& pyr,
                 PyramidTimings* timings) {
  const std::string err = params.validate();
  if (!err.empty()) throw std::invalid_argument(err);
  if (image.empty() || image.cols < 1 || image.rows < 1) throw std::invalid_argument("empty image");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("image must be 8-bit GRAY or BGR");

  pyr.params = params;
  pyr.levels.resize(params.levels());
  PyramidTimings t;
  cv::Mat img = image;
  for (int l = 0; l < params.levels(); ++l) {
    if (l > 0) {
      cv::Mat down;
      cv::pyrDown(img, down);
      img = down;
    }
    LevelMaps& lev = pyr.levels[l];
    lev.T = params.T[l];
    lev.size = img.size();
    auto t0 = std::chrono::steady_clock::now();
    quantizedOrientations(img, params.blur_ksize, params.weak_threshold, params.vote_min,
                          lev.quantized);
    t.gradients_ms += msSince(t0);
    t0 = std::chrono::steady_clock::now();
    cv::Mat& spread_map = lev.spread;
    spread(lev.quantized, lev.T, spread_map);
    computeResponseMaps(spread_map, lev.response);
    linearize(lev.response, lev.T, lev);
    t.response_ms += msSince(t0);
  }
  pyr.color_map.release();
  if (color_map && image.channels() == 3) {
    const auto t0 = std::chrono::steady_clock::now();
    pyr.color_map = colorMap(image);
    t.color_ms = msSince(t0);
  }
  if (timings) *timings = t;
}

}  // namespace

std::shared_ptr<const FeaturePyramid> buildPyramid(const cv::Mat& image, const Params& params,
                                                   PyramidTimings* timings, bool color_map) {
  auto pyr = std::make_shared<FeaturePyramid>();
  fillPyramid(image, params, color_map, *pyr, timings);
  return pyr;
}

PyramidBuilder::PyramidBuilder(Params params) : params_(std::move(params)) {
  const std::string err = params_.validate();
  if (!err.empty()) throw std::invalid_argument(err);
}

std::shared_ptr<const FeaturePyramid> PyramidBuilder::build(const cv::Mat& image, PyramidTimings* timings) {
  // use_count 1 means only this builder still holds a pyramid, so it can be refilled.
  constexpr size_t kPoolSize = 4;
  std::shared_ptr<FeaturePyramid> pyr;
  for (const auto& p : pool_)
    if (p.use_count() == 1) { pyr = p; break; }
  if (!pyr) {
    pyr = std::make_shared<FeaturePyramid>();
    if (pool_.size() < kPoolSize) pool_.push_back(pyr);
  }
  fillPyramid(image, params_, color_maps_, *pyr, timings);
  return pyr;
}

}  // namespace dtt
