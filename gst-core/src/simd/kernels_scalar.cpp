#include "dtt/simd.hpp"
#include "kernels.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>

namespace dtt::simd {

uint8_t responseOf(int label, uint8_t mask) {
  // The best over the set orientations of 4 - circular distance in bins; tabulated once.
  static const auto table = [] {
    std::array<std::array<uint8_t, 256>, 8> t{};
    for (int l = 0; l < 8; ++l)
      for (int m = 0; m < 256; ++m) {
        int best = 0;
        for (int o = 0; o < 8; ++o) {
          if (!(m & (1 << o))) continue;
          const int d = std::abs(o - l);
          best = std::max(best, 4 - std::min(d, 8 - d));
        }
        t[l][m] = static_cast<uint8_t>(best);
      }
    return t;
  }();
  return table[label & 7][mask];
}

namespace detail {

const ResponseLut& responseLut() {
  static const ResponseLut lut = [] {
    ResponseLut l{};
    for (int o = 0; o < 8; ++o)
      for (int v = 0; v < 16; ++v) {
        l.lo[o][v] = responseOf(o, static_cast<uint8_t>(v));
        l.hi[o][v] = responseOf(o, static_cast<uint8_t>(v << 4));
      }
    return l;
  }();
  return lut;
}

void sumRowsPaddedScalar(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n) {
  for (size_t i = 0; i < roundUp16(n); ++i) {
    unsigned v = 0;
    for (size_t r = 0; r < nsrc; ++r) v += src[r][offset + i];
    dst[i] = static_cast<uint16_t>(std::min(v, 65535u));
  }
}

// The reference adds every row: its sums are exact everywhere, which the gate allows.
void sumRowsGatedScalar(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n, uint16_t) {
  sumRowsPaddedScalar(dst, src, nsrc, offset, n);
}

void sumSpreadWindow16Scalar(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                             size_t stride, size_t rows) {
  for (size_t j = 0; j < rows; ++j)
    for (size_t i = 0; i < 16; ++i) {
      unsigned v = 0;
      for (size_t r = 0; r < nsrc; ++r) v += responseOf(labels[r], src[r][j * stride + i]);
      dst[j * 16 + i] = static_cast<uint16_t>(std::min(v, 65535u));
    }
}

void sumSpreadWindow8Scalar(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                            size_t stride, size_t rows) {
  for (size_t j = 0; j < rows; ++j)
    for (size_t i = 0; i < 8; ++i) {
      unsigned v = 0;
      for (size_t r = 0; r < nsrc; ++r) v += responseOf(labels[r], src[r][j * stride + i]);
      dst[j * 8 + i] = static_cast<uint16_t>(std::min(v, 65535u));
    }
}

void sumSpreadRuns8Scalar(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                          const uint8_t* labels, size_t nsrc) {
  for (size_t k = 0; k < count; ++k)
    for (size_t i = 0; i < 8; ++i) {
      unsigned v = 0;
      for (size_t r = 0; r < nsrc; ++r) v += responseOf(labels[r], src[r][off[k] + i]);
      dst[k][i] = static_cast<uint16_t>(std::min(v, 65535u));
    }
}

// The reference path evaluates the definition directly, not the tables the SIMD paths use.
void responsesScalar(const uint8_t* spread, size_t n, uint8_t* const out[8]) {
  for (int o = 0; o < 8; ++o)
    for (size_t i = 0; i < n; ++i) out[o][i] = responseOf(o, spread[i]);
}

// The matcher's grid scans, by their definitions in simd.hpp, one cell at a time.

// The cells of the spans at or above thr and, with `peaks`, larger than the cells up to
// kPeakRadius before them and at least the cells up to kPeakRadius after them in their span.
size_t cellsAtGateScalar(int32_t* xy, const uint16_t* v, size_t stride, const Span* spans, size_t count, uint16_t thr,
                         bool peaks) {
  size_t found = 0;
  for (size_t s = 0; s < count; ++s) {
    const Span& sp = spans[s];
    const uint16_t* row = v + static_cast<size_t>(sp.y) * stride;
    for (int x = sp.x0; x <= sp.x1; ++x) {
      bool pass = row[x] >= thr;
      for (int d = 1; peaks && d <= kPeakRadius; ++d)
        pass = pass && (x - d < sp.x0 || row[x] > row[x - d]) && (x + d > sp.x1 || row[x] >= row[x + d]);
      if (pass) {
        xy[2 * found] = x;
        xy[2 * found + 1] = sp.y;
        ++found;
      }
    }
  }
  return found;
}

// Runs of cells equal to `value`, row by row within each row's extent.
size_t markedRunsScalar(Span* out, const uint8_t* marks, size_t stride, const int32_t* lo, const int32_t* hi, int y0,
                        int y1, uint8_t value) {
  size_t count = 0;
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* m = marks + static_cast<size_t>(y) * stride;
    int start = -1;  // first cell of the run being followed
    for (int x = lo[y]; x <= hi[y]; ++x) {
      if (m[x] == value && start < 0) start = x;
      if (m[x] != value && start >= 0) {
        out[count++] = {y, start, x - 1};
        start = -1;
      }
    }
    if (start >= 0) out[count++] = {y, start, hi[y]};
  }
  return count;
}

// Cell (x, y) with score v >= 1 stays unless a scored neighbour within kPeakRadius scores more,
// or as much and comes earlier in raster order.
size_t keepPeaksScalar(const PeakGrid& g, int32_t* xy, size_t n) {
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    const int x = xy[2 * i], y = xy[2 * i + 1];
    const uint16_t v = g.score[static_cast<size_t>(y) * g.stride + x];
    bool peak = v >= 1;
    for (int dy = -kPeakRadius; peak && dy <= kPeakRadius; ++dy)
      for (int dx = -kPeakRadius; peak && dx <= kPeakRadius; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if ((!dx && !dy) || nx < 0 || nx > g.x_max || ny < 0 || ny > g.y_max) continue;
        const size_t at = static_cast<size_t>(ny) * g.stride + nx;
        if (g.mark && g.mark[at] != g.gen) continue;
        const uint16_t u = g.score[at];
        peak = !(u > v || (u == v && (dy < 0 || (dy == 0 && dx < 0))));
      }
    if (peak) {
      xy[2 * kept] = x;
      xy[2 * kept + 1] = y;
      ++kept;
    }
  }
  return kept;
}

}  // namespace detail
}  // namespace dtt::simd

// The gradients' row loops, compiled with the baseline flags.
#define DTT_ROW_ISA Scalar
#include "gradient_rows.hpp"
#undef DTT_ROW_ISA
