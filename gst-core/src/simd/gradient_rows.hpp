// The gradients' row loops (the Kernels entries gradientRow3 ... voteRow, documented in simd.hpp),
// written once as plain loops that the compiler vectorizes: each per-ISA kernel file defines
// DTT_ROW_ISA (Scalar, SSE or AVX2) and includes this header, so the same loops are compiled with
// that file's flags and named <entry><ISA>. The baseline x86-64 of the scalar file lacks the
// 32-bit multiplies and shifts they need; SSE4.1 and AVX2 have them.
//
// Included once per translation unit, no include guard on purpose.
#ifndef DTT_ROW_ISA
#error "define DTT_ROW_ISA (Scalar, SSE or AVX2) before including gradient_rows.hpp"
#endif

#include "kernels.hpp"

#include <cstdint>
#include <initializer_list>

#define DTT_ROW_CAT2(name, isa) name##isa
#define DTT_ROW_CAT(name, isa) DTT_ROW_CAT2(name, isa)
#define DTT_ROW(name) DTT_ROW_CAT(name, DTT_ROW_ISA)

namespace dtt::simd::detail {
// Internal linkage: the helpers are compiled with each file's flags, and the linker must not pick
// an AVX2 copy of an inline function for the baseline file.
namespace {

// Orientation bin (0..7 over 0-180 deg) of a gradient: bin k holds the angles within 11.25 deg
// of 22.5k, as cv::linemod rounds (its 16 buckets over 360 deg, folded to 8). Axis-aligned
// gradients, the commonest on man-made objects, then sit in the middle of a bin, so noise does not
// split them between two. Tangent comparisons instead of atan2, branch-free so the loops below
// vectorize.
inline int orientationBin(int dx, int dy) {
  const int flip = dy < 0 || (dy == 0 && dx < 0);  // fold to [0, 180) deg
  dx = flip ? -dx : dx;
  dy = flip ? -dy : dy;
  const int ax = dx < 0 ? -dx : dx;
  // phi = angle to the x axis in [0, 90]; the thresholds are tan 11.25, 33.75, 56.25 and 78.75
  // (times 10^4). Right of the y axis the bin is the number of thresholds phi reaches; left of
  // it, theta = 180 - phi counts down from bin 8 = 0.
  const int y = dy * 10000;
  const int ge = (y >= ax * 1989) + (y >= ax * 6682) + (y >= ax * 14966) + (y >= ax * 50273);
  const int gt = (y > ax * 1989) + (y > ax * 6682) + (y > ax * 14966) + (y > ax * 50273);
  return dx >= 0 ? ge : (8 - gt) & 7;
}

// The channel with the largest squared magnitude: its gradient (bx, by) and that magnitude.
// Branch-free, so the row loops vectorize.
inline int strongest(int gx0, int gy0, int gx1, int gy1, int gx2, int gy2, int& bx, int& by) {
  bx = gx0;
  by = gy0;
  int best = gx0 * gx0 + gy0 * gy0;
  const int m1 = gx1 * gx1 + gy1 * gy1;
  bx = m1 > best ? gx1 : bx;
  by = m1 > best ? gy1 : by;
  best = m1 > best ? m1 : best;
  const int m2 = gx2 * gx2 + gy2 * gy2;
  bx = m2 > best ? gx2 : bx;
  by = m2 > best ? gy2 : by;
  return m2 > best ? m2 : best;
}

// The Sobel gradients of pixel x of one channel from its rows above (a), at (b) and below (c):
// cv::Sobel's 3x3 kernels, x-1 and x+1 given explicitly so the borders can replicate.
inline void sobelAt(const uint8_t* a, const uint8_t* b, const uint8_t* c, int l, int x, int r, int& gx, int& gy) {
  gx = (a[r] - a[l]) + 2 * (b[r] - b[l]) + (c[r] - c[l]);
  gy = (c[l] + 2 * c[x] + c[r]) - (a[l] + 2 * a[x] + a[r]);
}

}  // namespace

void DTT_ROW(gradientRow3)(const int16_t* __restrict gx0, const int16_t* __restrict gy0,
                           const int16_t* __restrict gx1, const int16_t* __restrict gy1,
                           const int16_t* __restrict gx2, const int16_t* __restrict gy2, int n,
                           int32_t* __restrict m, uint8_t* __restrict b) {
  for (int x = 0; x < n; ++x) {
    int bx, by;
    m[x] = strongest(gx0[x], gy0[x], gx1[x], gy1[x], gx2[x], gy2[x], bx, by);
    b[x] = static_cast<uint8_t>(orientationBin(bx, by));
  }
}

void DTT_ROW(gradientRow1)(const int16_t* __restrict gx, const int16_t* __restrict gy, int n,
                           int32_t* __restrict m, uint8_t* __restrict b) {
  for (int x = 0; x < n; ++x) {
    const int cx = gx[x], cy = gy[x];
    m[x] = cx * cx + cy * cy;
    b[x] = static_cast<uint8_t>(orientationBin(cx, cy));
  }
}

// The matching path needs no magnitudes, only the bin of the strongest channel and whether its
// squared magnitude passes the weak threshold (`strong`) and is non-zero (`voter`). The Sobel is
// computed in the same pass, from three rows of each 8-bit channel: no 16-bit gradient planes
// written and read back, four bytes a pixel and channel that pushed the rest out of cache. The
// columns 1..n-2 in the vectorized loop, then the two border columns (replicated; both at once
// for a one-pixel-wide image).
void DTT_ROW(sobelFlagsRow3)(const uint8_t* __restrict a0, const uint8_t* __restrict b0,
                             const uint8_t* __restrict c0, const uint8_t* __restrict a1,
                             const uint8_t* __restrict b1, const uint8_t* __restrict c1,
                             const uint8_t* __restrict a2, const uint8_t* __restrict b2,
                             const uint8_t* __restrict c2, int n, int32_t t2, uint8_t* __restrict bins,
                             uint8_t* __restrict strong, uint8_t* __restrict voter) {
  for (int x = 1; x + 1 < n; ++x) {
    int gx0, gy0, gx1, gy1, gx2, gy2, bx, by;
    sobelAt(a0, b0, c0, x - 1, x, x + 1, gx0, gy0);
    sobelAt(a1, b1, c1, x - 1, x, x + 1, gx1, gy1);
    sobelAt(a2, b2, c2, x - 1, x, x + 1, gx2, gy2);
    const int best = strongest(gx0, gy0, gx1, gy1, gx2, gy2, bx, by);
    bins[x] = static_cast<uint8_t>(orientationBin(bx, by));
    strong[x] = best > t2 ? 255 : 0;
    voter[x] = best > 0 ? 255 : 0;
  }
  for (int x : {0, n - 1}) {
    if (x > 0 && x < n - 1) continue;
    const int l = x > 0 ? x - 1 : 0, r = x + 1 < n ? x + 1 : n - 1;
    int gx0, gy0, gx1, gy1, gx2, gy2, bx, by;
    sobelAt(a0, b0, c0, l, x, r, gx0, gy0);
    sobelAt(a1, b1, c1, l, x, r, gx1, gy1);
    sobelAt(a2, b2, c2, l, x, r, gx2, gy2);
    const int best = strongest(gx0, gy0, gx1, gy1, gx2, gy2, bx, by);
    bins[x] = static_cast<uint8_t>(orientationBin(bx, by));
    strong[x] = best > t2 ? 255 : 0;
    voter[x] = best > 0 ? 255 : 0;
  }
}

void DTT_ROW(sobelFlagsRow1)(const uint8_t* __restrict a, const uint8_t* __restrict b,
                             const uint8_t* __restrict c, int n, int32_t t2, uint8_t* __restrict bins,
                             uint8_t* __restrict strong, uint8_t* __restrict voter) {
  for (int x = 1; x + 1 < n; ++x) {
    int gx, gy;
    sobelAt(a, b, c, x - 1, x, x + 1, gx, gy);
    const int m = gx * gx + gy * gy;
    bins[x] = static_cast<uint8_t>(orientationBin(gx, gy));
    strong[x] = m > t2 ? 255 : 0;
    voter[x] = m > 0 ? 255 : 0;
  }
  for (int x : {0, n - 1}) {
    if (x > 0 && x < n - 1) continue;
    int gx, gy;
    sobelAt(a, b, c, x > 0 ? x - 1 : 0, x, x + 1 < n ? x + 1 : n - 1, gx, gy);
    const int m = gx * gx + gy * gy;
    bins[x] = static_cast<uint8_t>(orientationBin(gx, gy));
    strong[x] = m > t2 ? 255 : 0;
    voter[x] = m > 0 ? 255 : 0;
  }
}

// Only pixels with a gradient vote: flat areas have no orientation to give.
void DTT_ROW(histogramRow)(const uint8_t* b, const uint8_t* voter, int n, uint32_t* out) {
  for (int x = 1; x + 1 < n; ++x)
    out[x] = ((voter[x - 1] ? 1u : 0u) << (4 * b[x - 1])) + ((voter[x] ? 1u : 0u) << (4 * b[x])) +
             ((voter[x + 1] ? 1u : 0u) << (4 * b[x + 1]));
}

// vote_min 5..8: at most one nibble can reach it, and c + 8 - vote_min sets that nibble's bit 3
// exactly then (no carry: c <= 9); gathering the eight bit-3s into one byte gives the label's bit
// directly.
void DTT_ROW(voteRow)(const uint32_t* r0, const uint32_t* r1, const uint32_t* r2, const uint8_t* s, int n,
                      uint32_t bias, uint8_t* q) {
  for (int x = 1; x + 1 < n; ++x) {
    const uint32_t hit = (((r0[x] + r1[x] + r2[x]) + bias) & 0x88888888u) >> 3;
    uint32_t bit = 0;
    for (int o = 0; o < 8; ++o) bit |= ((hit >> (4 * o)) & 1u) << o;
    q[x] = static_cast<uint8_t>(s[x] ? bit : 0);
  }
}

}  // namespace dtt::simd::detail

#undef DTT_ROW
#undef DTT_ROW_CAT
#undef DTT_ROW_CAT2
