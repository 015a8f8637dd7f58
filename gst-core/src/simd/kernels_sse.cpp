// SSE4.1/SSSE3 kernels; this file is compiled with -mssse3 -msse4.1.
#include "kernels.hpp"
#include "grid_scans_128.hpp"

#include <immintrin.h>

namespace dtt::simd::detail {

void sumRowsPaddedSSE(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n) {
  const size_t m = roundUp16(n);
  for (size_t i = 0; i < m; i += 16) {
    __m128i lo = _mm_setzero_si128(), hi = lo;
    for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
      const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
      __m128i a = _mm_setzero_si128(), b = a;
      size_t r = r0;
      for (; r + 2 <= r1; r += 2) {
        a = _mm_add_epi8(a, _mm_loadu_si128(reinterpret_cast<const __m128i*>(src[r] + offset + i)));
        b = _mm_add_epi8(b, _mm_loadu_si128(reinterpret_cast<const __m128i*>(src[r + 1] + offset + i)));
      }
      if (r < r1) a = _mm_add_epi8(a, _mm_loadu_si128(reinterpret_cast<const __m128i*>(src[r] + offset + i)));
      a = _mm_add_epi8(a, b);  // at most 63 rows of 4: no 8-bit overflow
      lo = _mm_adds_epu16(lo, _mm_cvtepu8_epi16(a));
      hi = _mm_adds_epu16(hi, _mm_cvtepu8_epi16(_mm_srli_si128(a, 8)));
    }
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i), lo);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i + 8), hi);
  }
}

// SSE adds every row (exact sums; the gate allows them): only AVX2 stops early.
void sumRowsGatedSSE(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n, uint16_t) {
  sumRowsPaddedSSE(dst, src, nsrc, offset, n);
}

namespace {

// Responses of 16 spread bitmasks to orientation o: the two nibbles through o's tables.
inline __m128i lookUp(const ResponseLut& lut, int o, __m128i s) {
  const __m128i low_mask = _mm_set1_epi8(0x0f);
  const __m128i tl = _mm_load_si128(reinterpret_cast<const __m128i*>(lut.lo[o]));
  const __m128i th = _mm_load_si128(reinterpret_cast<const __m128i*>(lut.hi[o]));
  return _mm_max_epu8(_mm_shuffle_epi8(tl, _mm_and_si128(s, low_mask)),
                      _mm_shuffle_epi8(th, _mm_and_si128(_mm_srli_epi16(s, 4), low_mask)));
}

inline __m128i load16(const uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); }

// NJ window rows (up to 4) of bitmasks at once: one label's tables serve NJ row loads.
template <int NJ>
void spreadWindowRowsSSE(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc, size_t stride,
                         size_t base) {
  const ResponseLut& lut = responseLut();
  __m128i lo[NJ], hi[NJ];
  for (int j = 0; j < NJ; ++j) lo[j] = hi[j] = _mm_setzero_si128();
  for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
    const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
    __m128i a[NJ];
    for (int j = 0; j < NJ; ++j) a[j] = _mm_setzero_si128();
    for (size_t r = r0; r < r1; ++r) {
      const uint8_t* p = src[r] + base;
      const int o = labels[r] & 7;
      for (int j = 0; j < NJ; ++j) a[j] = _mm_add_epi8(a[j], lookUp(lut, o, load16(p + j * stride)));
    }
    for (int j = 0; j < NJ; ++j) {  // at most 63 rows of 4: no 8-bit overflow
      lo[j] = _mm_adds_epu16(lo[j], _mm_cvtepu8_epi16(a[j]));
      hi[j] = _mm_adds_epu16(hi[j], _mm_cvtepu8_epi16(_mm_srli_si128(a[j], 8)));
    }
  }
  for (int j = 0; j < NJ; ++j) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + 16 * j), lo[j]);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + 16 * j + 8), hi[j]);
  }
}

}  // namespace

void sumSpreadWindow8SSE(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                         size_t stride, size_t rows) {
  const ResponseLut& lut = responseLut();
  for (size_t j = 0; j < rows; j += 2) {  // two rows of 8 per register
    const bool two = j + 1 < rows;
    __m128i lo = _mm_setzero_si128(), hi = lo;
    for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
      const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
      __m128i a = _mm_setzero_si128();
      for (size_t r = r0; r < r1; ++r) {
        const uint8_t* p = src[r] + j * stride;
        const __m128i row0 = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
        const __m128i row1 = two ? _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + stride)) : _mm_setzero_si128();
        a = _mm_add_epi8(a, lookUp(lut, labels[r] & 7, _mm_unpacklo_epi64(row0, row1)));
      }
      lo = _mm_adds_epu16(lo, _mm_cvtepu8_epi16(a));
      hi = _mm_adds_epu16(hi, _mm_cvtepu8_epi16(_mm_srli_si128(a, 8)));
    }
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + 8 * j), lo);
    if (two) _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + 8 * j + 8), hi);
  }
}

void sumSpreadRuns8SSE(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                       const uint8_t* labels, size_t nsrc) {
  const ResponseLut& lut = responseLut();
  for (size_t k = 0; k < count; k += 2) {  // two runs a register
    const bool two = k + 1 < count;
    const size_t o0 = off[k], o1 = two ? off[k + 1] : off[k];
    __m128i lo = _mm_setzero_si128(), hi = lo;
    for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
      const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
      __m128i a = _mm_setzero_si128();
      for (size_t r = r0; r < r1; ++r) {
        const __m128i s = _mm_unpacklo_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(src[r] + o0)),
                                             _mm_loadl_epi64(reinterpret_cast<const __m128i*>(src[r] + o1)));
        a = _mm_add_epi8(a, lookUp(lut, labels[r] & 7, s));
      }
      lo = _mm_adds_epu16(lo, _mm_cvtepu8_epi16(a));
      hi = _mm_adds_epu16(hi, _mm_cvtepu8_epi16(_mm_srli_si128(a, 8)));
    }
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst[k]), lo);
    if (two) _mm_storeu_si128(reinterpret_cast<__m128i*>(dst[k + 1]), hi);
  }
}

void sumSpreadWindow16SSE(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                          size_t stride, size_t rows) {
  size_t j = 0;
  for (; j + 4 <= rows; j += 4) spreadWindowRowsSSE<4>(dst + 16 * j, src, labels, nsrc, stride, j * stride);
  switch (rows - j) {
    case 3: spreadWindowRowsSSE<3>(dst + 16 * j, src, labels, nsrc, stride, j * stride); break;
    case 2: spreadWindowRowsSSE<2>(dst + 16 * j, src, labels, nsrc, stride, j * stride); break;
    case 1: spreadWindowRowsSSE<1>(dst + 16 * j, src, labels, nsrc, stride, j * stride); break;
    default: break;
  }
}

void responsesSSE(const uint8_t* spread, size_t n, uint8_t* const out[8]) {
  const ResponseLut& lut = responseLut();
  const __m128i low_mask = _mm_set1_epi8(0x0f);
  size_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m128i s = _mm_loadu_si128(reinterpret_cast<const __m128i*>(spread + i));
    const __m128i lo = _mm_and_si128(s, low_mask);
    const __m128i hi = _mm_and_si128(_mm_srli_epi16(s, 4), low_mask);
    for (int o = 0; o < 8; ++o) {
      const __m128i tl = _mm_load_si128(reinterpret_cast<const __m128i*>(lut.lo[o]));
      const __m128i th = _mm_load_si128(reinterpret_cast<const __m128i*>(lut.hi[o]));
      const __m128i r = _mm_max_epu8(_mm_shuffle_epi8(tl, lo), _mm_shuffle_epi8(th, hi));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out[o] + i), r);
    }
  }
  if (i < n) {
    uint8_t* rest[8];
    for (int o = 0; o < 8; ++o) rest[o] = out[o] + i;
    responsesScalar(spread + i, n - i, rest);
  }
}

// The matcher's grid scans (grid_scans_128.hpp).

// The spans' cells at the gate, 16 compared at once, the neighbours in the span 8 at once.
size_t cellsAtGateSSE(int32_t* xy, const uint16_t* v, size_t stride, const Span* spans, size_t count, uint16_t thr,
                      bool peaks) {
  return cellsAtGate128(xy, v, stride, spans, count, thr, peaks, AtLeastWord128());
}

// The runs of stamped cells, 16 stamps compared at once.
size_t markedRunsSSE(Span* out, const uint8_t* marks, size_t stride, const int32_t* lo, const int32_t* hi, int y0,
                     int y1, uint8_t value) {
  return markedRuns128(out, marks, stride, lo, hi, y0, y1, value, EqualChunk128());
}

// The 5x5 peak test, one neighbourhood row a register.
size_t keepPeaksSSE(const PeakGrid& g, int32_t* xy, size_t n) { return keepPeaks128(g, xy, n); }

}  // namespace dtt::simd::detail

// The gradients' row loops, compiled for SSE4.1.
#define DTT_ROW_ISA SSE
#include "gradient_rows.hpp"
#undef DTT_ROW_ISA
