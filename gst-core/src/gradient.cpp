#include "dtt/gradient.hpp"

#include "dtt/simd.hpp"
#include "scratch_store.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <utility>
#include <stdexcept>
#include <vector>

namespace dtt {
namespace {

// The row loops are entries of the SIMD kernel table (simd.hpp; the loops themselves in
// simd/gradient_rows.hpp, compiled once per instruction set), so DTT_SIMD and simd::setActive
// choose them as they choose the matcher's.

// Per-thread scratch buffers: reusing them avoids fresh page faults on every frame, which cost
// more than the arithmetic on virtual machines.
// Each matrix is a header over its own store, which only grows: every image size (pyramid
// levels, parts of frames of any size) reuses the same memory.
struct Scratch {
  cv::Mat blurred, mag2, bins, strong, voters, horiz;
  std::vector<cv::Mat> src_planes, dx_planes, dy_planes;
  std::vector<uint32_t> hsum;
  using Store = std::vector<uint8_t>;
  Store s_blurred, s_mag2, s_bins, s_strong, s_voters, s_horiz, s_src[3], s_dx[3], s_dy[3];
};
Scratch& scratch(cv::Size) {
  thread_local Scratch s;
  return s;
}
// Points `m` at `store` as a `size` matrix of `type`, so that OpenCV's create() on it allocates
// nothing.
cv::Mat& fitIn(cv::Mat& m, Scratch::Store& store, cv::Size size, int type) {
  m = viewInStore(store, size, type);
  return m;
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
    Scratch& sc = scratch(image.size());
    cv::Mat& blurred = fitIn(sc.blurred, sc.s_blurred, image.size(), image.type());
    const int k = blur_ksize | 1;
    cv::GaussianBlur(image, blurred, cv::Size(k, k), 0, 0, cv::BORDER_REPLICATE);
    return blurred;
  }
  return image;
}

// Sobel per channel, into planes: planar channels keep the per-pixel loops contiguous, so the
// compiler vectorizes them. The 8-bit image is split before the Sobel: a third of the bytes of
// splitting its 16-bit gradients after.
struct Planes {
  int cn = 1;
  const int16_t* gx[3] = {};
  const int16_t* gy[3] = {};
};
Scratch& sobelPlanes(const cv::Mat& src) {
  Scratch& sc = scratch(src.size());
  const int cn = src.channels();
  sc.dx_planes.resize(cn);
  sc.dy_planes.resize(cn);
  sc.src_planes.resize(cn);
  for (int c = 0; c < cn; ++c) {
    fitIn(sc.dx_planes[c], sc.s_dx[c], src.size(), CV_16S);
    fitIn(sc.dy_planes[c], sc.s_dy[c], src.size(), CV_16S);
    fitIn(sc.src_planes[c], sc.s_src[c], src.size(), CV_8U);
  }
  if (cn == 1) {
    sobel(src, sc.dx_planes[0], sc.dy_planes[0]);
    return sc;
  }
  cv::split(src, sc.src_planes);
  for (int c = 0; c < cn; ++c) sobel(sc.src_planes[c], sc.dx_planes[c], sc.dy_planes[c]);
  return sc;
}
Planes rowOf(const Scratch& sc, int cn, int y) {
  Planes p;
  p.cn = cn;
  for (int c = 0; c < cn; ++c) {
    p.gx[c] = sc.dx_planes[c].ptr<int16_t>(y);
    p.gy[c] = sc.dy_planes[c].ptr<int16_t>(y);
  }
  return p;
}

// Per pixel: the channel with the largest squared magnitude gives the bin. mag2 is int32.
void binsAndMagnitude(const cv::Mat& src, cv::Mat& mag2, cv::Mat& bins) {
  const simd::Kernels& k = simd::kernels();
  const Scratch& sc = sobelPlanes(src);
  mag2.create(src.size(), CV_32S);
  bins.create(src.size(), CV_8U);
  for (int y = 0; y < src.rows; ++y) {
    const Planes p = rowOf(sc, src.channels(), y);
    if (p.cn == 3)
      k.gradientRow3(p.gx[0], p.gy[0], p.gx[1], p.gy[1], p.gx[2], p.gy[2], src.cols, mag2.ptr<int32_t>(y),
                     bins.ptr<uint8_t>(y));
    else k.gradientRow1(p.gx[0], p.gy[0], src.cols, mag2.ptr<int32_t>(y), bins.ptr<uint8_t>(y));
  }
}

// The same bins, with the strong and voter masks instead of the magnitudes; the Sobel is done
// here, row by row, from the 8-bit channels (border rows and columns replicated, as cv::Sobel's
// BORDER_REPLICATE).
void binsAndFlags(const cv::Mat& src, double t2, cv::Mat& bins, cv::Mat& strong, cv::Mat& voters) {
  const simd::Kernels& kern = simd::kernels();
  Scratch& sc = scratch(src.size());
  const int cn = src.channels(), w = src.cols, h = src.rows;
  std::vector<cv::Mat>& planes = sc.src_planes;
  if (cn == 1) {
    planes.assign(1, src);
  } else {
    planes.resize(cn);
    for (int c = 0; c < cn; ++c) fitIn(planes[c], sc.s_src[c], src.size(), CV_8U);
    cv::split(src, planes);
  }
  bins.create(src.size(), CV_8U);
  strong.create(src.size(), CV_8U);
  voters.create(src.size(), CV_8U);
  // m > t2 for an integer m is m > floor(t2).
  const int32_t t = t2 >= 2147483647.0 ? 2147483647 : static_cast<int32_t>(std::floor(std::max(t2, -1.0)));
  for (int y = 0; y < h; ++y) {
    const uint8_t *a[3], *b[3], *c[3];
    for (int k = 0; k < cn; ++k) {
      a[k] = planes[k].ptr<uint8_t>(std::max(y - 1, 0));
      b[k] = planes[k].ptr<uint8_t>(y);
      c[k] = planes[k].ptr<uint8_t>(std::min(y + 1, h - 1));
    }
    uint8_t *bn = bins.ptr<uint8_t>(y), *st = strong.ptr<uint8_t>(y), *v = voters.ptr<uint8_t>(y);
    if (cn == 3)
      kern.sobelFlagsRow3(a[0], b[0], c[0], a[1], b[1], c[1], a[2], b[2], c[2], w, t, bn, st, v);
    else
      kern.sobelFlagsRow1(a[0], b[0], c[0], w, t, bn, st, v);
  }
}

// 3x3 majority vote with nibble-packed histograms: bin b adds 1 << 4b, so the sum of the 9
// neighbours holds one count (at most 9) per orientation in each nibble.
void vote(const cv::Mat& bins, const cv::Mat& voters, const cv::Mat& strong, int vote_min, cv::Mat& quantized) {
  const simd::Kernels& k = simd::kernels();
  const int w = bins.cols, h = bins.rows;
  quantized.create(bins.size(), CV_8U);
  quantized.setTo(0);
  if (w < 3 || h < 3) return;
  // Row histograms in a ring of three rows: the vote of row y needs rows y-1..y+1 only, and a
  // whole-image buffer (four bytes a pixel) would only push the other maps out of cache.
  std::vector<uint32_t>& hsum = scratch(bins.size()).hsum;
  hsum.resize(static_cast<size_t>(w) * 3);
  auto ring = [&](int y) { return &hsum[static_cast<size_t>(y % 3) * w]; };
  for (int y = 0; y < 2; ++y) k.histogramRow(bins.ptr<uint8_t>(y), voters.ptr<uint8_t>(y), w, ring(y));
  vote_min = std::clamp(vote_min, 1, 9);
  const uint32_t bias = static_cast<uint32_t>(std::max(0, 8 - vote_min)) * 0x11111111u;
  for (int y = 1; y + 1 < h; ++y) {
    k.histogramRow(bins.ptr<uint8_t>(y + 1), voters.ptr<uint8_t>(y + 1), w, ring(y + 1));
    const uint32_t* r0 = ring(y - 1);
    const uint32_t* r1 = ring(y);
    const uint32_t* r2 = ring(y + 1);
    const uint8_t* s = strong.ptr<uint8_t>(y);
    uint8_t* q = quantized.ptr<uint8_t>(y);
    if (vote_min >= 5 && vote_min <= 8) {  // 9 would need a negative bias: the loop below
      k.voteRow(r0, r1, r2, s, w, bias, q);
      continue;
    }
    for (int x = 1; x + 1 < w; ++x) {  // a low vote count can tie: take the largest count
      const uint32_t counts = r0[x] + r1[x] + r2[x];
      if (s[x]) {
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
  cv::Mat voters = magnitude > 0;
  vote(bins, voters, strong, vote_min, quantized);
}

void quantizedOrientations(const cv::Mat& image, int blur_ksize, float weak_threshold,
                           int vote_min, cv::Mat& quantized, cv::Mat* magnitude) {
  Scratch& sc = scratch(image.size());
  cv::Mat& bins = fitIn(sc.bins, sc.s_bins, image.size(), CV_8U);
  cv::Mat& strong = fitIn(sc.strong, sc.s_strong, image.size(), CV_8U);
  cv::Mat& voters = fitIn(sc.voters, sc.s_voters, image.size(), CV_8U);
  const double t2 = static_cast<double>(weak_threshold) * weak_threshold;
  if (!magnitude) {
    binsAndFlags(prepare(image, blur_ksize), t2, bins, strong, voters);
    vote(bins, voters, strong, vote_min, quantized);
    return;
  }
  cv::Mat& mag2 = fitIn(sc.mag2, sc.s_mag2, image.size(), CV_32S);
  binsAndMagnitude(prepare(image, blur_ksize), mag2, bins);
  cv::compare(mag2, t2, strong, cv::CMP_GT);
  cv::compare(mag2, 0, voters, cv::CMP_GT);
  vote(bins, voters, strong, vote_min, quantized);
  mag2.convertTo(*magnitude, CV_32F);
  cv::sqrt(*magnitude, *magnitude);
}

void spread(const cv::Mat& quantized, int T, cv::Mat& out) {
  CV_Assert(quantized.type() == CV_8U && T >= 1);
  const int w = quantized.cols, h = quantized.rows;
  const int lo = -(T / 2), hi = T - 1 - T / 2;  // window [x+lo, x+hi]
  Scratch& sc = scratch(quantized.size());
  cv::Mat& horiz = fitIn(sc.horiz, sc.s_horiz, quantized.size(), CV_8U);
  horiz.setTo(0);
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
