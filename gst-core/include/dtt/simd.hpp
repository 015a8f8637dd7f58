// Run-time selection of the SIMD kernels (scalar reference, SSE, AVX2).
#pragma once

#include <cstddef>
#include <cstdint>

namespace dtt::simd {

// Entries sumRowsPadded reads and writes for n positions.
constexpr size_t roundUp16(size_t n) { return (n + 15) & ~static_cast<size_t>(15); }

enum class Level { Scalar = 0, SSE = 1, AVX2 = 2 };

struct Kernels {
  // dst[i] = sum over r < nsrc of src[r][offset + i] for i < round_up(n, 16): reads and writes
  // that many positions, so short spans need no scalar tail and no pointer array of their own
  // (the caller makes them readable and writable). Sums up to 63 rows in 8 bits in registers
  // (63 * 4 <= 255), then widens to 16 bits, saturating: the coarse levels' hot loop.
  void (*sumRowsPadded)(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n);
  // dst[j*16 + i] = sum over r < nsrc of responseOf(labels[r], src[r][j*stride + i]), i < 16,
  // j < rows: a window of 16-wide rows of spread bitmasks, the responses looked up on the fly
  // (SIMD shuffles), every row pointer read once (the pixel search). For levels whose eight
  // precomputed response memories would not fit in cache: the bitmask is one byte a pixel for all
  // orientations.
  void (*sumSpreadWindow16)(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                            size_t stride, size_t rows);
  // The same over 8 columns (dst[j*8 + i], i < 8, reading 8 bytes a row): windows up to 8 wide
  // (the pixel search for T <= 7) pack two rows in 16 bytes, four in an AVX2 register.
  void (*sumSpreadWindow8)(uint16_t* dst, const uint8_t* const* src, const uint8_t* labels, size_t nsrc,
                           size_t stride, size_t rows);
  // Up to four runs of 8 positions of the same rows at once: dst[k][i] = sum over r < nsrc of
  // responseOf(labels[r], src[r][off[k] + i]), i < 8, k < count (1..4). Windows on the finest
  // grid are mostly 5-7 cells wide: packing runs fills the registers a 16-wide span would half use.
  void (*sumSpreadRuns8)(uint16_t* const* dst, const size_t* off, size_t count, const uint8_t* const* src,
                         const uint8_t* labels, size_t nsrc);
  // For each orientation o, out[o][i] = response of orientation o to the spread bitmask spread[i].
  void (*responses)(const uint8_t* spread, size_t n, uint8_t* const out[8]);
};

Level detected();                 // best level this CPU supports
Level active();                   // level currently used by the engine
void setActive(Level level);      // clamped to detected(); for tests and benchmarks
const Kernels& kernels(Level level);
inline const Kernels& kernels() { return kernels(active()); }
const char* name(Level level);

// Response of orientation `label` to a spread bitmask (reference definition, used by all paths):
// the best over the set orientations of 4 - their circular distance in bins, i.e. 4, 3, 2, 1, 0
// for 0, 22.5, 45, 67.5 and 90 deg apart (|cos| of the angle, 1 .92 .71 .38 0, on a 0-4 scale),
// LINE-2D's similarity. cv::linemod (OpenCV 4.6) uses the same table, so scores compare one to
// one.
uint8_t responseOf(int label, uint8_t mask);

}  // namespace dtt::simd
