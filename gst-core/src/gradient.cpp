#include "dtt/gradient.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace dtt {
namespace {

// Orientation bin (0..7 over 0-180 deg) of a gradient, from tangent comparisons instead of atan2.
inline uint8_t orientationBin(int dx, int dy) {
  if (dy < 0) { dx = -dx; dy = -dy; }      // fold to 0-180 deg
  const int ax = dx < 0 ? -dx : dx;
  int b;                                     // bin of the angle to the x axis within 0-90 deg
  if (dy * 1000 < ax * 414) b = 0;           // tan 22.5
  else if (dy < ax) b = 1;
  else if (dy * 1000 < ax * 2414) b = 2;     // tan 67.5
  else b = 3;
  return static_cast<uint8_t>(dx >= 0 ? b : 7 - b);
}

void sobel(const cv::Mat& src, cv::Mat& dx, cv::Mat& dy) {
  cv::Sobel(src, dx, CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
  cv::Sobel(src, dy, CV_16S, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
}

cv::Mat prepare(const cv::Mat& image, int blur_ksize) {
  if (image.empty()) throw std::invalid_argument("empty image");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("image must be 8-bit GRAY or BGR");
  if (blur_ksize > 1) {
    cv::Mat blurred;
    const int k = blur_ksize | 1;
    cv::GaussianBlur(image, blurred, cv::Size(k, k), 0, 0, cv::BORDER_REPLICATE);
    return blurred;
  }
  return image;
}

// Per pixel: the channel with the largest squared magnitude gives the bin. mag2 is int32.
void binsAndMagnitude(const cv::Mat& src, cv::Mat& mag2, cv::Mat& bins) {
  cv::Mat dx, dy;
  sobel(src, dx, dy);
  const int cn = src.channels();
  mag2.create(src.size(), CV_32S);
  bins.create(src.size(), CV_8U);
  for (int y = 0; y < src.rows; ++y) {
    const int16_t* px = dx.ptr<int16_t>(y);
    const int16_t* py = dy.ptr<int16_t>(y);
    int32_t* m = mag2.ptr<int32_t>(y);
    uint8_t* b = bins.ptr<uint8_t>(y);
    for (int x = 0; x < src.cols; ++x) {
      int best = 0, bx = 0, by = 0;
      for (int c = 0; c < cn; ++c) {
        const int gx = px[x * cn + c], gy = py[x * cn + c];
        const int mm = gx * gx + gy * gy;
        if (mm > best) { best = mm; bx = gx; by = gy; }
      }
      m[x] = best;
      b[x] = orientationBin(bx, by);
    }
  }
}

// 3x3 majority vote with nibble-packed histograms: bin b adds 1 << 4b, so the sum of the 9
// neighbours holds one count (at most 9) per orientation in each nibble.
void vote(const cv::Mat& bins, const cv::Mat& strong, int vote_min, cv::Mat& quantized) {
  const int w = bins.cols, h = bins.rows;
  quantized.create(bins.size(), CV_8U);
  quantized.setTo(0);
  if (w < 3 || h < 3) return;
  std::vector<uint32_t> hsum(static_cast<size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y) {
    const uint8_t* b = bins.ptr<uint8_t>(y);
    uint32_t* out = &hsum[static_cast<size_t>(y) * w];
    for (int x = 1; x + 1 < w; ++x)
      out[x] = (1u << (4 * b[x - 1])) + (1u << (4 * b[x])) + (1u << (4 * b[x + 1]));
  }
  vote_min = std::clamp(vote_min, 1, 9);
  const uint32_t bias = static_cast<uint32_t>(8 - vote_min) * 0x11111111u;
  for (int y = 1; y + 1 < h; ++y) {
    const uint32_t* r0 = &hsum[static_cast<size_t>(y - 1) * w];
    const uint32_t* r1 = r0 + w;
    const uint32_t* r2 = r1 + w;
    const uint8_t* s = strong.ptr<uint8_t>(y);
    uint8_t* q = quantized.ptr<uint8_t>(y);
    for (int x = 1; x + 1 < w; ++x) {
      if (!s[x]) continue;
      const uint32_t counts = r0[x] + r1[x] + r2[x];
      if (vote_min >= 5) {
        // At most one nibble can reach vote_min; c + 8 - vote_min sets bit 3 exactly then.
        const uint32_t hit = (counts + bias) & 0x88888888u;
        if (hit) q[x] = static_cast<uint8_t>(1u << (__builtin_ctz(hit) >> 2));
      } else {
        int best = 0, label = -1;
        for (int o = 0; o < 8; ++o) {
          const int c = (counts >> (4 * o)) & 0xf;
          if (c > best) { best = c; label = o; }
        }
        if (best >= vote_min) q[x] = static_cast<uint8_t>(1u << label);
      }
    }
  }
}

}  // namespace

void computeGradients(const cv::Mat& image, int blur_ksize, cv::Mat& magnitude, cv::Mat& bins) {
  cv::Mat mag2;
  binsAndMagnitude(prepare(image, blur_ksize), mag2, bins);
  mag2.convertTo(magnitude, CV_32F);
  cv::sqrt(magnitude, magnitude);
}

void quantize(const cv::Mat& magnitude, const cv::Mat& bins, float weak_threshold, int vote_min,
              cv::Mat& quantized) {
  CV_Assert(magnitude.type() == CV_32F && bins.type() == CV_8U && magnitude.size() == bins.size());
  cv::Mat strong = magnitude > weak_threshold;
  vote(bins, strong, vote_min, quantized);
}

void quantizedOrientations(const cv::Mat& image, int blur_ksize, float weak_threshold,
                           int vote_min, cv::Mat& quantized, cv::Mat* magnitude) {
  cv::Mat mag2, bins;
  binsAndMagnitude(prepare(image, blur_ksize), mag2, bins);
  const double t2 = static_cast<double>(weak_threshold) * weak_threshold;
  cv::Mat strong = mag2 > t2;
  vote(bins, strong, vote_min, quantized);
  if (magnitude) {
    mag2.convertTo(*magnitude, CV_32F);
    cv::sqrt(*magnitude, *magnitude);
  }
}

void spread(const cv::Mat& quantized, int T, cv::Mat& out) {
  CV_Assert(quantized.type() == CV_8U && T >= 1);
  const int w = quantized.cols, h = quantized.rows;
  const int lo = -(T / 2), hi = T - 1 - T / 2;  // window [x+lo, x+hi]
  cv::Mat horiz(quantized.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < h; ++y) {
    const uint8_t* s = quantized.ptr<uint8_t>(y);
    uint8_t* d = horiz.ptr<uint8_t>(y);
    for (int k = lo; k <= hi; ++k) {
      const int x0 = std::max(0, -k), x1 = std::min(w, w - k);
      for (int x = x0; x < x1; ++x) d[x] |= s[x + k];
    }
  }
  out.create(quantized.size(), CV_8U);
  out.setTo(0);
  for (int y = 0; y < h; ++y) {
    uint8_t* d = out.ptr<uint8_t>(y);
    for (int k = lo; k <= hi; ++k) {
      const int yy = y + k;
      if (yy < 0 || yy >= h) continue;
      const uint8_t* s = horiz.ptr<uint8_t>(yy);
      for (int x = 0; x < w; ++x) d[x] |= s[x];
    }
  }
}

}  // namespace dtt
