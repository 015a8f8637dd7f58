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

}  // namespace detail
}  // namespace dtt::simd
