// AVX2 kernels; this file is compiled with -mavx2.
#include "kernels.hpp"

#include <immintrin.h>

namespace dtt::simd::detail {

void accumulateAVX2(uint16_t* dst, const uint8_t* src, size_t n) {
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m128i s0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i));
    const __m128i s1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i + 16));
    __m256i* d = reinterpret_cast<__m256i*>(dst + i);
    _mm256_storeu_si256(d, _mm256_adds_epu16(_mm256_loadu_si256(d), _mm256_cvtepu8_epi16(s0)));
    _mm256_storeu_si256(d + 1,
                        _mm256_adds_epu16(_mm256_loadu_si256(d + 1), _mm256_cvtepu8_epi16(s1)));
  }
  if (i + 16 <= n) {
    const __m128i s0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i));
    __m256i* d = reinterpret_cast<__m256i*>(dst + i);
    _mm256_storeu_si256(d, _mm256_adds_epu16(_mm256_loadu_si256(d), _mm256_cvtepu8_epi16(s0)));
    i += 16;
  }
  accumulateScalar(dst + i, src + i, n - i);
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

}  // namespace dtt::simd::detail
