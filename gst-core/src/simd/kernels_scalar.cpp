#include "dtt/simd.hpp"
#include "kernels.hpp"

#include <algorithm>

namespace dtt::simd {

uint8_t responseOf(int label, uint8_t mask) {
  if (mask & (1u << label)) return 4;
  const int prev = (label + 7) % 8, next = (label + 1) % 8;
  if (mask & ((1u << prev) | (1u << next))) return 3;
  return 0;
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

void accumulateScalar(uint16_t* dst, const uint8_t* src, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const unsigned v = dst[i] + src[i];
    dst[i] = static_cast<uint16_t>(std::min(v, 65535u));
  }
}

void sumRowsScalar(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    unsigned v = 0;
    for (size_t r = 0; r < nsrc; ++r) v += src[r][i];
    dst[i] = static_cast<uint16_t>(std::min(v, 65535u));
  }
}

void sumRows16Scalar(uint16_t* dst, const uint8_t* const* src, size_t nsrc) { sumRowsScalar(dst, src, nsrc, 16); }

// The reference path evaluates the definition directly, not the tables the SIMD paths use.
void responsesScalar(const uint8_t* spread, size_t n, uint8_t* const out[8]) {
  for (int o = 0; o < 8; ++o)
    for (size_t i = 0; i < n; ++i) out[o][i] = responseOf(o, spread[i]);
}

}  // namespace detail
}  // namespace dtt::simd
