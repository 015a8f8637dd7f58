// The matcher's grid scans (Kernels::cellsAtGate, markedRuns, keepPeaks; simd.hpp defines them,
// kernels_scalar.cpp is the reference) on 128-bit registers. SSE2 is all they need;
// included by kernels_sse.cpp and kernels_avx2.cpp, so each compiles them with its own flags (the
// AVX2 file gets the VEX encodings). Internal linkage, so no AVX2 copy serves the SSE file.
#pragma once

#include "kernels.hpp"

#include <emmintrin.h>

#include <algorithm>

namespace dtt::simd::detail {
namespace {

inline __m128i load128(const void* p) { return _mm_loadu_si128(static_cast<const __m128i*>(p)); }

// The bits of the first m cells of a word (all 64 for m >= 64).
inline uint64_t firstBits(size_t m) { return m >= 64 ? ~uint64_t{0} : (uint64_t{1} << m) - 1; }

// Bit i set where v[i] >= thr for the 16 cells v[0..16): v >= thr exactly when thr -sat v is 0.
inline uint32_t atLeast16(const uint16_t* v, __m128i thr) {
  const __m128i zero = _mm_setzero_si128();
  const __m128i a = _mm_cmpeq_epi16(_mm_subs_epu16(thr, load128(v)), zero);
  const __m128i b = _mm_cmpeq_epi16(_mm_subs_epu16(thr, load128(v + 8)), zero);
  return static_cast<uint32_t>(_mm_movemask_epi8(_mm_packs_epi16(a, b)));
}

// Bit i set where p[i] >= thr for the first min(m, 64) cells (m >= 1), 16 at a time: reads
// p[0 .. roundUp16(min(m, 64))).
struct AtLeastWord128 {
  uint64_t operator()(const uint16_t* p, size_t m, uint16_t thr) const {
    const __m128i t = _mm_set1_epi16(static_cast<short>(thr));
    uint64_t b = 0;
    for (size_t i = 0; i < 64 && i < m; i += 16) b |= static_cast<uint64_t>(atLeast16(p + i, t)) << i;
    return b & firstBits(m);
  }
};

// The stamps p[0..16) equal to `value` (left >= 1 of them wanted): their bits, n = min(left, 16).
struct EqualChunk128 {
  uint32_t operator()(const uint8_t* p, int left, uint8_t value, int& n) const {
    n = left < 16 ? left : 16;
    return static_cast<uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(load128(p), _mm_set1_epi8(static_cast<char>(value)))));
  }
};

// Kernels::markedRuns, a chunk of stamps (EqualChunk: 16 or 32) compared at once, the runs read off
// the bits: a run that reaches a chunk's end goes on in the next.
template <typename EqualChunk>
inline size_t markedRuns128(Span* out, const uint8_t* marks, size_t stride, const int32_t* lo, const int32_t* hi,
                            int y0, int y1, uint8_t value, EqualChunk equalChunk) {
  size_t count = 0;
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* m = marks + static_cast<size_t>(y) * stride;
    const int end = hi[y];
    int start = -1;  // first cell of the run being followed
    for (int x = lo[y]; x <= end;) {
      int n;
      uint32_t bits = equalChunk(m + x, end - x + 1, value, n);
      const uint32_t valid = n >= 32 ? ~0u : (1u << n) - 1;
      bits &= valid;
      for (int i = 0; i < n;) {
        if (start < 0) {  // find the next marked cell
          const uint32_t b = bits >> i;
          if (!b) break;
          i += __builtin_ctz(b);
          start = x + i;
        }
        const uint32_t gap = (~bits & valid) >> i;  // then the next unmarked one
        if (!gap) break;
        i += __builtin_ctz(gap);
        out[count++] = {y, start, x + i - 1};
        start = -1;
      }
      x += n;
    }
    if (start >= 0) out[count++] = {y, start, end};
  }
  return count;
}

// The cells of word w (cells 64w ..) of the span v[0..n) that beat their neighbours within 2 in
// it, 8 cells at a time. Reads v[64w - 2 .. min(n, 64w + 64) + 10).
inline uint64_t spanPeaksWord128(const uint16_t* v, size_t n, size_t w) {
  static_assert(kPeakRadius == 2, "two neighbours each side");
  const __m128i lane = _mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7), zero = _mm_setzero_si128();
  const __m128i ones = _mm_set1_epi16(-1);
  uint64_t keep = 0;
  const size_t end = std::min(n, 64 * w + 64);
  for (size_t i = 64 * w; i < end; i += 8) {
    const uint16_t* p = v + i;
    // Lane j's neighbour at -d lies before the span when j - d < -i, the one at +d past it when
    // j + d > n - 1 - i: both bounds clamped, so they stay small in 16 bits.
    const __m128i lo = _mm_set1_epi16(static_cast<short>(-static_cast<int>(std::min<size_t>(i, 8))));
    const __m128i hi = _mm_set1_epi16(static_cast<short>(std::min<size_t>(n - 1 - i, 16)));
    const __m128i c = load128(p);
    __m128i ok = ones;
    for (int d = 1; d <= kPeakRadius; ++d) {
      const __m128i dd = _mm_set1_epi16(static_cast<short>(d));
      const __m128i left = load128(p - d), right = load128(p + d);
      // Beats the earlier neighbour (c > left) or it lies outside the span; at least the later.
      const __m128i gt_left = _mm_xor_si128(_mm_cmpeq_epi16(_mm_subs_epu16(c, left), zero), ones);
      const __m128i ge_right = _mm_cmpeq_epi16(_mm_subs_epu16(right, c), zero);
      const __m128i left_out = _mm_cmplt_epi16(_mm_sub_epi16(lane, dd), lo);
      const __m128i right_out = _mm_cmpgt_epi16(_mm_add_epi16(lane, dd), hi);
      ok = _mm_and_si128(ok, _mm_and_si128(_mm_or_si128(gt_left, left_out), _mm_or_si128(ge_right, right_out)));
    }
    const uint32_t m = static_cast<uint32_t>(_mm_movemask_epi8(_mm_packs_epi16(ok, zero))) & 0xff;
    keep |= static_cast<uint64_t>(m) << (i - 64 * w);
  }
  return keep;
}

// Kernels::cellsAtGate, a word of 64 cells at a time: the gate's bits (AtLeastWord, the file's
// widest compare), the neighbour test only for words with a cell at the gate, then the set bits.
template <typename AtLeastWord>
inline size_t cellsAtGate128(int32_t* xy, const uint16_t* v, size_t stride, const Span* spans, size_t count,
                             uint16_t thr, bool peaks, AtLeastWord atLeastWord) {
  size_t found = 0;
  for (size_t s = 0; s < count; ++s) {
    const Span& sp = spans[s];
    const uint16_t* p = v + static_cast<size_t>(sp.y) * stride + sp.x0;
    const size_t n = static_cast<size_t>(sp.x1 - sp.x0 + 1);
    for (size_t w = 0; w * 64 < n; ++w) {
      uint64_t bits = atLeastWord(p + 64 * w, n - 64 * w, thr);
      if (peaks && bits) bits &= spanPeaksWord128(p, n, w);
      for (; bits; bits &= bits - 1) {
        xy[2 * found] = sp.x0 + static_cast<int32_t>(64 * w) + __builtin_ctzll(bits);
        xy[2 * found + 1] = sp.y;
        ++found;
      }
    }
  }
  return found;
}

// Kernels::keepPeaks, one neighbourhood row of 8 lanes (dx = -2..5, the last three unused) at a
// time. Branch-free per row: on clutter most cells of a window reach the gate, and a branch per
// neighbour mispredicts half the time.
inline size_t keepPeaks128(const PeakGrid& g, int32_t* xy, size_t n) {
  static_assert(kPeakRadius == 2, "one 8-lane row covers the 5 neighbours");
  const __m128i lane = _mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7);  // dx = lane - 2
  const __m128i two = _mm_set1_epi16(2), ones = _mm_set1_epi16(-1), zero = _mm_setzero_si128();
  const __m128i before = _mm_cmplt_epi16(lane, two), self = _mm_cmpeq_epi16(lane, two);
  const __m128i gen = _mm_set1_epi8(static_cast<char>(g.gen));
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    const int x = xy[2 * i], y = xy[2 * i + 1];
    const uint16_t v = g.score[static_cast<size_t>(y) * g.stride + x];
    if (v == 0) continue;
    // Lanes that are neighbours inside the grid (2 - x <= lane <= x_max - x + 2, lane <= 4); the
    // others can never suppress. The bounds clamped to 0..8 to stay small in 16 bits.
    const int first = std::clamp(2 - x, 0, 8), last = std::clamp(g.x_max - x + 2, -1, 4);
    const __m128i inside = _mm_andnot_si128(
        _mm_or_si128(_mm_cmplt_epi16(lane, _mm_set1_epi16(static_cast<short>(first))),
                     _mm_cmpgt_epi16(lane, _mm_set1_epi16(static_cast<short>(last)))),
        ones);
    const __m128i vv = _mm_set1_epi16(static_cast<short>(v)), v1 = _mm_set1_epi16(static_cast<short>(v - 1));
    __m128i beaten = zero;
    for (int d = -kPeakRadius; d <= kPeakRadius; ++d) {
      const int ny = y + d;
      if (ny < 0 || ny > g.y_max) continue;
      // A neighbour wins with a larger score, or an equal one earlier in raster order: u > limit.
      __m128i limit = d < 0 ? v1 : d > 0 ? vv : _mm_or_si128(_mm_and_si128(before, v1), _mm_andnot_si128(before, vv));
      __m128i valid = d == 0 ? _mm_andnot_si128(self, inside) : inside;
      const size_t at = static_cast<size_t>(ny) * g.stride + x;  // lanes start 2 before: the grids are padded
      if (g.mark) {
        const __m128i m = _mm_cmpeq_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(g.mark + at - 2)), gen);
        valid = _mm_and_si128(valid, _mm_unpacklo_epi8(m, m));
      }
      const __m128i u = load128(g.score + at - 2);
      limit = _mm_or_si128(limit, _mm_andnot_si128(valid, ones));  // invalid: 0xffff
      beaten = _mm_or_si128(beaten, _mm_subs_epu16(u, limit));
    }
    if (_mm_movemask_epi8(_mm_cmpeq_epi16(beaten, zero)) == 0xffff) {
      xy[2 * kept] = x;
      xy[2 * kept + 1] = y;
      ++kept;
    }
  }
  return kept;
}

}  // namespace
}  // namespace dtt::simd::detail
