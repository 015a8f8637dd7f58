#include "area_resize.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dtt {
namespace {

// One source sample's share of one destination sample along an axis: OpenCV's DecimateAlpha,
// built by the same rule (computeResizeAreaTab) so that the weights are the same floats.
struct Share {
  int src;
  int dst;
  float alpha;
};

std::vector<Share> areaShares(int ssize, int dsize) {
  const double scale = 1. / (static_cast<double>(dsize) / ssize);
  std::vector<Share> tab;
  tab.reserve(static_cast<size_t>(ssize) * 2);
  for (int dx = 0; dx < dsize; ++dx) {
    const double fsx1 = dx * scale;
    const double fsx2 = fsx1 + scale;
    const double cell = std::min(scale, ssize - fsx1);
    int sx1 = static_cast<int>(std::ceil(fsx1)), sx2 = static_cast<int>(std::floor(fsx2));
    sx2 = std::min(sx2, ssize - 1);
    sx1 = std::min(sx1, sx2);
    if (sx1 - fsx1 > 1e-3) tab.push_back({sx1 - 1, dx, static_cast<float>((sx1 - fsx1) / cell)});
    for (int sx = sx1; sx < sx2; ++sx) tab.push_back({sx, dx, static_cast<float>(1.0 / cell)});
    if (fsx2 - sx2 > 1e-3) tab.push_back({sx2, dx, static_cast<float>(std::min(std::min(fsx2 - sx2, 1.), cell) / cell)});
  }
  return tab;
}

// The shares of one destination sample, in source order: first share and count.
struct Span {
  int first;
  int count;
};

std::vector<Span> spans(const std::vector<Share>& tab, int dsize) {
  std::vector<Span> out(static_cast<size_t>(dsize), Span{0, 0});
  for (size_t k = 0; k < tab.size(); ++k) {
    Span& s = out[static_cast<size_t>(tab[k].dst)];
    if (s.count++ == 0) s.first = static_cast<int>(k);
  }
  return out;
}

// Four floats a pixel (B, G, R and a spare lane), so that one vector operation does a pixel.
struct alignas(16) Px {
  float v[4];
};

// One source row, 8-bit to float; the same conversion as uchar to float in C++.
void toFloat(const uchar* s, int n, float* d) {
  int i = 0;
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  for (; i + 16 <= n; i += 16) {
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s + i));
    const __m128i lo = _mm_unpacklo_epi8(b, zero), hi = _mm_unpackhi_epi8(b, zero);
    _mm_storeu_ps(d + i, _mm_cvtepi32_ps(_mm_unpacklo_epi16(lo, zero)));
    _mm_storeu_ps(d + i + 4, _mm_cvtepi32_ps(_mm_unpackhi_epi16(lo, zero)));
    _mm_storeu_ps(d + i + 8, _mm_cvtepi32_ps(_mm_unpacklo_epi16(hi, zero)));
    _mm_storeu_ps(d + i + 12, _mm_cvtepi32_ps(_mm_unpackhi_epi16(hi, zero)));
  }
#endif
  for (; i < n; ++i) d[i] = static_cast<float>(s[i]);
}

// out[dx] = sum over dx's shares, in order, of row[pixel] * alpha: OpenCV's order, four lanes at once.
void rowShares(const float* row, const std::vector<Share>& tab, const std::vector<Span>& sp, Px* out) {
  for (size_t dx = 0; dx < sp.size(); ++dx) {
    const Share* t = tab.data() + sp[dx].first;
    const int n = sp[dx].count;
#if defined(__SSE2__)
    __m128 acc = _mm_mul_ps(_mm_loadu_ps(row + t[0].src * 3), _mm_set1_ps(t[0].alpha));
    for (int k = 1; k < n; ++k) acc = _mm_add_ps(acc, _mm_mul_ps(_mm_loadu_ps(row + t[k].src * 3), _mm_set1_ps(t[k].alpha)));
    _mm_store_ps(out[dx].v, acc);
#else
    for (int c = 0; c < 4; ++c) {
      float acc = row[t[0].src * 3 + c] * t[0].alpha;
      for (int k = 1; k < n; ++k) acc = acc + row[t[k].src * 3 + c] * t[k].alpha;
      out[dx].v[c] = acc;
    }
#endif
  }
}

inline void mulAdd(Px& acc, const Px& b, float a) {  // acc += b * a, lane by lane
#if defined(__SSE2__)
  _mm_store_ps(acc.v, _mm_add_ps(_mm_load_ps(acc.v), _mm_mul_ps(_mm_load_ps(b.v), _mm_set1_ps(a))));
#else
  for (int c = 0; c < 4; ++c) acc.v[c] = acc.v[c] + b.v[c] * a;
#endif
}

inline void mul(Px& out, const Px& b, float a) {
#if defined(__SSE2__)
  _mm_store_ps(out.v, _mm_mul_ps(_mm_load_ps(b.v), _mm_set1_ps(a)));
#else
  for (int c = 0; c < 4; ++c) out.v[c] = b.v[c] * a;
#endif
}

}  // namespace

void resizeArea8UC3(const cv::Mat& src, cv::Size size, cv::Mat& dst) {
  const bool integer_ratio = src.cols % size.width == 0 && src.rows % size.height == 0;
  if (src.type() != CV_8UC3 || src.cols <= size.width || src.rows <= size.height || integer_ratio) {
    cv::resize(src, dst, size, 0, 0, cv::INTER_AREA);
    return;
  }
  const std::vector<Share> xtab = areaShares(src.cols, size.width);
  const std::vector<Share> ytab = areaShares(src.rows, size.height);
  const std::vector<Span> xspan = spans(xtab, size.width);
  // row: one source row as floats, plus a spare float so the last pixel's 4-wide load stays inside.
  std::vector<float> row(static_cast<size_t>(src.cols) * 3 + 1, 0.f);
  std::vector<Px> buf(static_cast<size_t>(size.width)), sum(static_cast<size_t>(size.width));
  cv::Mat out(size, CV_8UC3);
  int filled_sy = -1, prev_dy = ytab.front().dst;
  auto store = [&](int dy) {
    uchar* d = out.ptr<uchar>(dy);
    for (int dx = 0; dx < size.width; ++dx)
      for (int c = 0; c < 3; ++c) d[dx * 3 + c] = cv::saturate_cast<uchar>(sum[static_cast<size_t>(dx)].v[c]);
  };
  for (size_t j = 0; j < ytab.size(); ++j) {
    const Share& y = ytab[j];
    if (y.src != filled_sy) {  // a source row shared by two destination rows is summed once
      toFloat(src.ptr<uchar>(y.src), src.cols * 3, row.data());
      rowShares(row.data(), xtab, xspan, buf.data());
      filled_sy = y.src;
    }
    // OpenCV starts each destination row's sum at zero; 0 + b * a is b * a.
    const bool start = j == 0 || y.dst != prev_dy;
    if (start && j > 0) store(prev_dy);
    prev_dy = y.dst;
    for (int dx = 0; dx < size.width; ++dx) {
      if (start)
        mul(sum[static_cast<size_t>(dx)], buf[static_cast<size_t>(dx)], y.alpha);
      else
        mulAdd(sum[static_cast<size_t>(dx)], buf[static_cast<size_t>(dx)], y.alpha);
    }
  }
  store(prev_dy);
  dst = out;
}

}  // namespace dtt
