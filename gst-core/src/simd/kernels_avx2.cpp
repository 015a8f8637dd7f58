// AVX2 kernels; this file is compiled with -mavx2.
#include "kernels.hpp"
#include "grid_scans_128.hpp"

#include <immintrin.h>

namespace dtt::simd::detail {

namespace {

// Sums of 64 positions, 16 bits each: rows are added in 8 bits in registers (up to kChunkRows of
// them), then widened.
struct RowSums64 {
  __m256i w0 = _mm256_setzero_si256(), w1 = w0, w2 = w0, w3 = w0;
  // Rows r0..r1 (at most kChunkRows) at position `at` of each.
  void add(const uint8_t* const* src, size_t r0, size_t r1, size_t at) {
    __m256i a0 = _mm256_setzero_si256(), a1 = a0, b0 = a0, b1 = a0;
    size_t r = r0;
    for (; r + 2 <= r1; r += 2) {
      const uint8_t* p = src[r] + at;
      const uint8_t* q = src[r + 1] + at;
      a0 = _mm256_add_epi8(a0, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
      a1 = _mm256_add_epi8(a1, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32)));
      b0 = _mm256_add_epi8(b0, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q)));
      b1 = _mm256_add_epi8(b1, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q + 32)));
    }
    if (r < r1) {
      const uint8_t* p = src[r] + at;
      a0 = _mm256_add_epi8(a0, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
      a1 = _mm256_add_epi8(a1, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32)));
    }
    a0 = _mm256_add_epi8(a0, b0);  // at most 63 rows of 4: no 8-bit overflow
    a1 = _mm256_add_epi8(a1, b1);
    w0 = _mm256_adds_epu16(w0, _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a0)));
    w1 = _mm256_adds_epu16(w1, _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a0, 1)));
    w2 = _mm256_adds_epu16(w2, _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a1)));
    w3 = _mm256_adds_epu16(w3, _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a1, 1)));
  }
  // Whether any position holds at least `need`.
  bool any(uint16_t need) const {
    const __m256i v = _mm256_set1_epi16(static_cast<short>(need));
    const __m256i best = _mm256_max_epu16(_mm256_max_epu16(w0, w1), _mm256_max_epu16(w2, w3));
    return _mm256_movemask_epi8(_mm256_cmpeq_epi16(_mm256_max_epu16(best, v), best)) != 0;
  }
  void store(uint16_t* dst) const {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), w0);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 16), w1);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 32), w2);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 48), w3);
  }
};

}  // namespace

void sumRowsPaddedAVX2(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n) {
  const size_t m = roundUp16(n);
  size_t i = 0;
  // 64 positions at a time: one pointer load feeds two row loads (the coarse pass is one long span).
  for (; i + 64 <= m; i += 64) {
    RowSums64 w;
    for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) w.add(src, r0, r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc, offset + i);
    w.store(dst + i);
  }
  for (; i + 32 <= m; i += 32) {
    __m256i lo = _mm256_setzero_si256(), hi = lo;
    for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
      const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
      // Two accumulators halve the add chain of one register.
      __m256i a = _mm256_setzero_si256(), b = a;
      size_t r = r0;
      for (; r + 2 <= r1; r += 2) {
        a = _mm256_add_epi8(a, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src[r] + offset + i)));
        b = _mm256_add_epi8(b, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src[r + 1] + offset + i)));
      }
      if (r < r1) a = _mm256_add_epi8(a, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src[r] + offset + i)));
      a = _mm256_add_epi8(a, b);
      lo = _mm256_adds_epu16(lo, _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a)));
      hi = _mm256_adds_epu16(hi, _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a, 1)));
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + i), lo);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + i + 16), hi);
  }
  if (i < m) sumRowsPaddedSSE(dst + i, src, nsrc, offset + i, m - i);
}

// Rows per check of the gated sums: a check costs about what two rows do.
constexpr size_t kGateRows = 16;

void sumRowsGatedAVX2(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n,
                      uint16_t gate) {
  const size_t m = roundUp16(n);
  size_t i = 0;
  for (; i + 64 <= m; i += 64) {
    RowSums64 w;
    for (size_t r0 = 0; r0 < nsrc; r0 += kGateRows) {
      const size_t r1 = r0 + kGateRows < nsrc ? r0 + kGateRows : nsrc;
      w.add(src, r0, r1, offset + i);
      // Stop when no position can reach the gate with every remaining row at its maximum.
      const size_t left = (nsrc - r1) * kRowMax;
      if (r1 < nsrc && left < gate && !w.any(static_cast<uint16_t>(gate - left))) break;
    }
    w.store(dst + i);
  }
  if (i < m) sumRowsPaddedAVX2(dst + i, src, nsrc, offset + i, m - i);
}

namespace {

// Label o's nibble tables in both 128-bit lanes.
struct Tables256 {
  __m256i lo, hi;
};
inline Tables256 tablesOf(const ResponseLut& lut, int o) {
  return {_mm256_broadcastsi128_si256(_mm_load_si128(reinterpret_cast<const __m128i*>(lut.lo[o]))),
          _mm256_broadcastsi128_si256(_mm_load_si128(reinterpret_cast<const __m128i*>(lut.hi[o])))};
}
// Responses of 32 spread bitmasks through those tables.
inline __m256i lookUp(const Tables256& t, __m256i s) {
  const __m256i low_mask = _mm256_set1_epi8(0x0f);
  return _mm256_max_epu8(_mm256_shuffle_epi8(t.lo, _mm256_and_si256(s, low_mask)),
                         _mm256_shuffle_epi8(t.hi, _mm256_and_si256(_mm256_srli_epi16(s, 4), low_mask)));
}

}  // namespace

namespace {

// Two window rows per register, NP pairs (up to 3) at once: each 128-bit lane looks its row up
// through the label's tables broadcast to both lanes. With ODD the last pair is one row (its
// upper lane reads the same row again and is not stored).
template <int NP, bool ODD>
void spreadWindowPairsAVX2(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                           size_t stride, size_t base) {
  const ResponseLut& lut = responseLut();
  __m256i lo[NP], hi[NP];
  for (int j = 0; j < NP; ++j) lo[j] = hi[j] = _mm256_setzero_si256();
  for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
    const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
    __m256i a[NP];
    for (int j = 0; j < NP; ++j) a[j] = _mm256_setzero_si256();
    for (size_t r = r0; r < r1; ++r) {
      const Tables256 t = tablesOf(lut, labels[r] & 7);
      const uint8_t* p = src[r] + base;
      for (int j = 0; j < NP; ++j) {
        const uint8_t* q = p + 2 * j * stride;
        const uint8_t* q1 = ODD && j == NP - 1 ? q : q + stride;
        const __m256i s = _mm256_loadu2_m128i(reinterpret_cast<const __m128i*>(q1), reinterpret_cast<const __m128i*>(q));
        a[j] = _mm256_add_epi8(a[j], lookUp(t, s));
      }
    }
    for (int j = 0; j < NP; ++j) {  // at most 63 rows of 4: no 8-bit overflow
      lo[j] = _mm256_adds_epu16(lo[j], _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a[j])));
      hi[j] = _mm256_adds_epu16(hi[j], _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a[j], 1)));
    }
  }
  for (int j = 0; j < NP; ++j) {  // lo holds row 2j, hi row 2j + 1
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 32 * j), lo[j]);
    if (!ODD || j < NP - 1) _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + 32 * j + 16), hi[j]);
  }
}

}  // namespace

// Four rows of 8 per register: rows j, j+1 in the low lane, j+2, j+3 in the high one (missing
// rows read as zero bitmasks, whose responses are 0, and are not stored).
void sumSpreadWindow8AVX2(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                          size_t stride, size_t rows) {
  const ResponseLut& lut = responseLut();
  for (size_t j = 0; j < rows; j += 4) {
    const size_t nj = rows - j < 4 ? rows - j : 4;
    __m256i w0 = _mm256_setzero_si256(), w1 = w0;  // rows j, j+1 and j+2, j+3 in 16 bits
    for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
      const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
      __m256i a = _mm256_setzero_si256();
      for (size_t r = r0; r < r1; ++r) {
        const uint8_t* p = src[r] + j * stride;
        __m128i q[4];
        for (size_t k = 0; k < 4; ++k)
          q[k] = k < nj ? _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + k * stride)) : _mm_setzero_si128();
        const __m256i s = _mm256_inserti128_si256(_mm256_castsi128_si256(_mm_unpacklo_epi64(q[0], q[1])),
                                                  _mm_unpacklo_epi64(q[2], q[3]), 1);
        a = _mm256_add_epi8(a, lookUp(tablesOf(lut, labels[r] & 7), s));
      }
      w0 = _mm256_adds_epu16(w0, _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a)));
      w1 = _mm256_adds_epu16(w1, _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a, 1)));
    }
    uint16_t* d = dst + 8 * j;
    if (nj >= 2)
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(d), w0);
    else
      _mm_storeu_si128(reinterpret_cast<__m128i*>(d), _mm256_castsi256_si128(w0));
    if (nj == 4)
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(d + 16), w1);
    else if (nj == 3)
      _mm_storeu_si128(reinterpret_cast<__m128i*>(d + 16), _mm256_castsi256_si128(w1));
  }
}

// Four runs of 8 a register (a missing run repeats the first and is not stored).
void sumSpreadRuns8AVX2(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                        const uint8_t* labels, size_t nsrc) {
  if (count <= 2) {
    sumSpreadRuns8SSE(dst, off, count, src, labels, nsrc);
    return;
  }
  const ResponseLut& lut = responseLut();
  const size_t o0 = off[0], o1 = off[1], o2 = off[2], o3 = count > 3 ? off[3] : off[0];
  __m256i w0 = _mm256_setzero_si256(), w1 = w0;  // runs 0, 1 and 2, 3 in 16 bits
  for (size_t r0 = 0; r0 < nsrc; r0 += kChunkRows) {
    const size_t r1 = r0 + kChunkRows < nsrc ? r0 + kChunkRows : nsrc;
    __m256i a = _mm256_setzero_si256();
    for (size_t r = r0; r < r1; ++r) {
      const uint8_t* p = src[r];
      const __m128i q01 = _mm_unpacklo_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + o0)),
                                             _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + o1)));
      const __m128i q23 = _mm_unpacklo_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + o2)),
                                             _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + o3)));
      const __m256i s = _mm256_inserti128_si256(_mm256_castsi128_si256(q01), q23, 1);
      a = _mm256_add_epi8(a, lookUp(tablesOf(lut, labels[r] & 7), s));
    }
    w0 = _mm256_adds_epu16(w0, _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a)));
    w1 = _mm256_adds_epu16(w1, _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a, 1)));
  }
  _mm_storeu_si128(reinterpret_cast<__m128i*>(dst[0]), _mm256_castsi256_si128(w0));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(dst[1]), _mm256_extracti128_si256(w0, 1));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(dst[2]), _mm256_castsi256_si128(w1));
  if (count > 3) _mm_storeu_si128(reinterpret_cast<__m128i*>(dst[3]), _mm256_extracti128_si256(w1, 1));
}

void sumSpreadWindow16AVX2(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                           size_t stride, size_t rows) {
  size_t j = 0;
  for (; j + 6 <= rows; j += 6) spreadWindowPairsAVX2<3, false>(dst + 16 * j, src, labels, nsrc, stride, j * stride);
  uint16_t* d = dst + 16 * j;
  const size_t base = j * stride;
  switch (rows - j) {  // the rest in one pass too
    case 5: spreadWindowPairsAVX2<3, true>(d, src, labels, nsrc, stride, base); break;
    case 4: spreadWindowPairsAVX2<2, false>(d, src, labels, nsrc, stride, base); break;
    case 3: spreadWindowPairsAVX2<2, true>(d, src, labels, nsrc, stride, base); break;
    case 2: spreadWindowPairsAVX2<1, false>(d, src, labels, nsrc, stride, base); break;
    case 1: spreadWindowPairsAVX2<1, true>(d, src, labels, nsrc, stride, base); break;
    default: break;
  }
}

void responsesAVX2(const uint8_t* spread, size_t n, uint8_t* const out[8]) {
  const ResponseLut& lut = responseLut();
  const __m256i low_mask = _mm256_set1_epi8(0x0f);
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m256i s = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(spread + i));
    const __m256i lo = _mm256_and_si256(s, low_mask);
    const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(s, 4), low_mask);
    for (int o = 0; o < 8; ++o) {
      const __m256i tl = _mm256_broadcastsi128_si256(
          _mm_load_si128(reinterpret_cast<const __m128i*>(lut.lo[o])));
      const __m256i th = _mm256_broadcastsi128_si256(
          _mm_load_si128(reinterpret_cast<const __m128i*>(lut.hi[o])));
      const __m256i r =
          _mm256_max_epu8(_mm256_shuffle_epi8(tl, lo), _mm256_shuffle_epi8(th, hi));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[o] + i), r);
    }
  }
  if (i < n) {
    uint8_t* rest[8];
    for (int o = 0; o < 8; ++o) rest[o] = out[o] + i;
    responsesSSE(spread + i, n - i, rest);
  }
}

// The matcher's grid scans: the gate and the stamps compared 32 cells at a time, the peak tests as
// in the SSE file (grid_scans_128.hpp, here in VEX encodings): their neighbourhoods are 5 wide.

namespace {

// Bit i set where p[i] >= thr for the first min(m, 64) cells, 32 cells a compare while at least
// 17 are left (so the reads stay within roundUp16(min(m, 64))), then 16.
struct AtLeastWordAVX2 {
  uint64_t operator()(const uint16_t* p, size_t m, uint16_t thr) const {
    const __m256i t = _mm256_set1_epi16(static_cast<short>(thr)), zero = _mm256_setzero_si256();
    uint64_t b = 0;
    size_t i = 0;
    for (; i < 64 && i + 16 < m; i += 32) {
      const __m256i lo = _mm256_cmpeq_epi16(
          _mm256_subs_epu16(t, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + i))), zero);
      const __m256i hi = _mm256_cmpeq_epi16(
          _mm256_subs_epu16(t, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + i + 16))), zero);
      // packs works per 128-bit lane: cells 0-7, 16-23 | 8-15, 24-31; the permute restores the order.
      const __m256i packed = _mm256_permute4x64_epi64(_mm256_packs_epi16(lo, hi), 0xd8);
      b |= static_cast<uint64_t>(static_cast<uint32_t>(_mm256_movemask_epi8(packed))) << i;
    }
    if (i < 64 && i < m) b |= static_cast<uint64_t>(atLeast16(p + i, _mm_set1_epi16(static_cast<short>(thr)))) << i;
    return b & firstBits(m);
  }
};

}  // namespace

// The spans' cells at the gate, 32 compared at once, the neighbours in the span 8 at once.
size_t cellsAtGateAVX2(int32_t* xy, const uint16_t* v, size_t stride, const Span* spans, size_t count, uint16_t thr,
                       bool peaks) {
  return cellsAtGate128(xy, v, stride, spans, count, thr, peaks, AtLeastWordAVX2());
}

namespace {

// The stamps equal to `value` among the next 32 while more than 16 are wanted (so the reads stay
// within the 16 past the last one), else 16.
struct EqualChunkAVX2 {
  uint32_t operator()(const uint8_t* p, int left, uint8_t value, int& n) const {
    if (left <= 16) return EqualChunk128()(p, left, value, n);
    n = left < 32 ? left : 32;
    return static_cast<uint32_t>(_mm256_movemask_epi8(
        _mm256_cmpeq_epi8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)), _mm256_set1_epi8(static_cast<char>(value)))));
  }
};

}  // namespace

// The runs of stamped cells, 32 stamps compared at once.
size_t markedRunsAVX2(Span* out, const uint8_t* marks, size_t stride, const int32_t* lo, const int32_t* hi, int y0,
                      int y1, uint8_t value) {
  return markedRuns128(out, marks, stride, lo, hi, y0, y1, value, EqualChunkAVX2());
}

// The 5x5 peak test, one neighbourhood row a register (as the SSE file's).
size_t keepPeaksAVX2(const PeakGrid& g, int32_t* xy, size_t n) { return keepPeaks128(g, xy, n); }

}  // namespace dtt::simd::detail

// The gradients' row loops, compiled for AVX2.
#define DTT_ROW_ISA AVX2
#include "gradient_rows.hpp"
#undef DTT_ROW_ISA
