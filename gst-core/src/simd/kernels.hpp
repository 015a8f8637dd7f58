// Internal: per-ISA kernel entry points, each compiled in its own translation unit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "dtt/simd.hpp"

// Hidden from libgst-dtt-1.0's exports, as dtt/simd.hpp.
#pragma GCC visibility push(hidden)
namespace dtt::simd::detail {

using dtt::simd::roundUp16;

void responsesScalar(const uint8_t* spread, size_t n, uint8_t* const out[8]);
void sumRowsPaddedScalar(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n);
void sumRowsPaddedSSE(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n);
void sumRowsPaddedAVX2(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n);
void sumSpreadWindow16Scalar(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                             size_t stride, size_t rows);
void sumSpreadWindow16SSE(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                          size_t stride, size_t rows);
void sumSpreadWindow8Scalar(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                            size_t stride, size_t rows);
void sumSpreadWindow8SSE(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                         size_t stride, size_t rows);
void sumSpreadWindow8AVX2(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                          size_t stride, size_t rows);
void sumSpreadRuns8Scalar(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                          const uint8_t* labels, size_t nsrc);
void sumSpreadRuns8SSE(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                       const uint8_t* labels, size_t nsrc);
void sumSpreadRuns8AVX2(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                        const uint8_t* labels, size_t nsrc);
void sumSpreadWindow16AVX2(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                           size_t stride, size_t rows);
// The entries added for the matcher's grid scans and the gradients' row loops, declared from the
// table's own types (simd.hpp documents what each computes): <entry>Scalar in kernels_scalar.cpp,
// <entry>SSE in kernels_sse.cpp, <entry>AVX2 in kernels_avx2.cpp.
template <typename Pointer>
using KernelOf = std::remove_pointer_t<Pointer>;
#define DTT_DECLARE_KERNEL(entry) \
  KernelOf<decltype(Kernels::entry)> entry##Scalar, entry##SSE, entry##AVX2
DTT_DECLARE_KERNEL(sumRowsGated);
DTT_DECLARE_KERNEL(cellsAtGate);
DTT_DECLARE_KERNEL(markedRuns);
DTT_DECLARE_KERNEL(keepPeaks);
DTT_DECLARE_KERNEL(gradientRow3);
DTT_DECLARE_KERNEL(gradientRow1);
DTT_DECLARE_KERNEL(sobelFlagsRow3);
DTT_DECLARE_KERNEL(sobelFlagsRow1);
DTT_DECLARE_KERNEL(histogramRow);
DTT_DECLARE_KERNEL(voteRow);
#undef DTT_DECLARE_KERNEL

// Rows per 8-bit chunk: 63 responses of at most 4 fit in a byte.
constexpr size_t kRowMax = 4;  // a response's largest value (dtt::kMaxResponse)
constexpr size_t kChunkRows = 63;
void responsesSSE(const uint8_t* spread, size_t n, uint8_t* const out[8]);
void responsesAVX2(const uint8_t* spread, size_t n, uint8_t* const out[8]);

// Nibble lookup tables: response of orientation o to the low (orientations 0-3) and high
// (4-7) nibble of a spread bitmask; the response is the max of both.
struct ResponseLut {
  alignas(32) uint8_t lo[8][16];
  alignas(32) uint8_t hi[8][16];
};
const ResponseLut& responseLut();

}  // namespace dtt::simd::detail
#pragma GCC visibility pop
