// Run-time selection of the SIMD kernels (scalar reference, SSE, AVX2).
#pragma once

#include <cstddef>
#include <cstdint>

// Internal to libgst-dtt-1.0: hidden, so the shared library does not export it.
#pragma GCC visibility push(hidden)
namespace dtt::simd {

// Entries sumRowsPadded reads and writes for n positions.
constexpr size_t roundUp16(size_t n) { return (n + 15) & ~static_cast<size_t>(15); }

enum class Level { Scalar = 0, SSE = 1, AVX2 = 2 };

// Half-size of the neighbourhood on the matcher's finest grid over which keepPeaks and
// cellsAtGate want a candidate to be the maximum (2 cells: two peaks of one template closer than
// that are one object).
constexpr int kPeakRadius = 2;

// A run of cells x0..x1 of row y of a grid (the matcher's spans).
struct Span {
  int32_t y, x0, x1;
};

// A grid of raw scores as keepPeaks reads it.
struct PeakGrid {
  const uint16_t* score = nullptr;  // cell (x, y) at score[y * stride + x]
  const uint8_t* mark = nullptr;    // cell scored where mark[y * stride + x] == gen; nullptr: all are
  size_t stride = 0;
  int x_max = -1, y_max = -1;       // the last column and row of the grid
  uint8_t gen = 0;
};

// All kernels of one level: the matcher, the gradients and the pyramid fetch the table once per
// call (kernels()) and call through it, so DTT_SIMD and setActive reach every hot loop.
struct Kernels {
  // dst[i] = sum over r < nsrc of src[r][offset + i] for i < round_up(n, 16): reads and writes
  // that many positions, so short spans need no scalar tail and no pointer array of their own
  // (the caller makes them readable and writable). Sums up to 63 rows in 8 bits in registers
  // (63 * 4 <= 255), then widens to 16 bits, saturating: the coarse levels' hot loop.
  void (*sumRowsPadded)(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n);
  // The same where the sum reaches `gate`; elsewhere dst[i] is some value below `gate`. A block
  // of positions may stop adding rows once none of them can reach it any more (each row adds at
  // most kMaxResponse): on a coarse level most blocks of clutter cannot after half the rows.
  void (*sumRowsGated)(uint16_t* dst, const uint8_t* const* src, size_t nsrc, size_t offset, size_t n,
                       uint16_t gate);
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

  // The matcher's scans of its score grids, whole lists of cells per call.
  //
  // The cells of the spans (in order) whose score v[y * stride + x] reaches thr, written as (x, y)
  // pairs to xy (room for every cell of the spans); returns how many. With `peaks`, only those that
  // also beat their neighbours within kPeakRadius in their span: for d = 1, 2 larger than the
  // cell at x - d unless x - d < x0, at least the cell at x + d unless x + d > x1 (ties go to the
  // first). Reads a span's row from x0 - 2 to x1 + 15 (the grids are padded): compares 16 or 32
  // cells at a time, so the gate costs no branch per cell, and the neighbour test spares keepPeaks
  // most of the cells at the gate.
  size_t (*cellsAtGate)(int32_t* xy, const uint16_t* v, size_t stride, const Span* spans, size_t count, uint16_t thr,
                        bool peaks);
  // The runs of cells stamped `value` in rows y0..y1 of a grid of stamps (row y at marks + y *
  // stride), each row only within its extent lo[y]..hi[y] (none where lo[y] > hi[y]), in order, as
  // spans into `out` (room for (hi[y] - lo[y] + 2) / 2 a row); returns how many. Reads a row from
  // lo[y] to hi[y] + 15 (the grids are padded): 16 or 32 stamps compared at once.
  size_t (*markedRuns)(Span* out, const uint8_t* marks, size_t stride, const int32_t* lo, const int32_t* hi, int y0,
                       int y1, uint8_t value);
  // Keeps, in their order, the cells (xy[2i], xy[2i + 1]), i < n, of `g` whose score v is at least
  // 1 and beats every scored cell within kPeakRadius (in both directions, inside the grid): no
  // neighbour scores more, and none earlier in raster order scores as much. Compacts xy in place
  // and returns how many cells are left. Reads each neighbourhood row from x - 2 to x + 5 (in the
  // score grid and the marks).
  size_t (*keepPeaks)(const PeakGrid& g, int32_t* xy, size_t n);

  // The gradients' row loops (gradient.cpp), one row of n pixels per call. LINE-2D's orientation
  // bin (0..7, as cv::linemod rounds) of the strongest of three channels' gradients, or of one
  // channel's: m[x] its squared magnitude, b[x] its bin, x < n.
  void (*gradientRow3)(const int16_t* gx0, const int16_t* gy0, const int16_t* gx1, const int16_t* gy1,
                       const int16_t* gx2, const int16_t* gy2, int n, int32_t* m, uint8_t* b);
  void (*gradientRow1)(const int16_t* gx, const int16_t* gy, int n, int32_t* m, uint8_t* b);
  // The same from three 8-bit rows per channel (above a, at b, below c: the Sobel computed on the
  // way, borders replicated), without magnitudes: bins[x], and strong[x] / voter[x] = 255 where the
  // squared magnitude is > t2 / > 0, else 0, for x < n.
  void (*sobelFlagsRow3)(const uint8_t* a0, const uint8_t* b0, const uint8_t* c0, const uint8_t* a1,
                         const uint8_t* b1, const uint8_t* c1, const uint8_t* a2, const uint8_t* b2,
                         const uint8_t* c2, int n, int32_t t2, uint8_t* bins, uint8_t* strong, uint8_t* voter);
  void (*sobelFlagsRow1)(const uint8_t* a, const uint8_t* b, const uint8_t* c, int n, int32_t t2, uint8_t* bins,
                         uint8_t* strong, uint8_t* voter);
  // Nibble-packed histogram of the bins b[x-1..x+1] of the pixels that vote (voter[] != 0), bin k
  // counting 1 << 4k: out[x] for 1 <= x < n - 1.
  void (*histogramRow)(const uint8_t* b, const uint8_t* voter, int n, uint32_t* out);
  // The 3x3 majority vote for vote_min 5..8 from three rows of histograms, bias = (8 - vote_min) *
  // 0x11111111: q[x] = the bit of the bin counted at least vote_min times, 0 if none or s[x] == 0,
  // for 1 <= x < n - 1. (At 5 or more only one bin can reach it; 9 would need a negative bias.)
  void (*voteRow)(const uint32_t* r0, const uint32_t* r1, const uint32_t* r2, const uint8_t* s, int n,
                  uint32_t bias, uint8_t* q);
};

Level detected();                 // best level this CPU supports
Level allowed();                  // detected(), capped by DTT_SIMD=scalar|sse when set
Level active();                   // level currently used by the engine
void setActive(Level level);      // clamped to allowed(); for tests and benchmarks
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
#pragma GCC visibility pop
