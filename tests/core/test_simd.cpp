// The SSE and AVX2 kernels equal the scalar reference, result for result, and so does the pipeline.
#include "dtt/matcher.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/simd.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

namespace {

using dtt::simd::Level;

// Restores the engine's SIMD level when a test ends, even on failure.
struct LevelGuard {
  Level saved = dtt::simd::active();
  ~LevelGuard() { dtt::simd::setActive(saved); }
};

std::vector<Level> simdLevels() {
  std::vector<Level> out;
  for (Level l : {Level::SSE, Level::AVX2})
    if (dtt::simd::detected() >= l) out.push_back(l);
  return out;
}

// The scalar reference too, for the kernels checked against their definition.
std::vector<Level> allLevels() {
  std::vector<Level> levels = simdLevels();
  levels.insert(levels.begin(), Level::Scalar);
  return levels;
}

// The SIMD levels the engine can be switched to: DTT_SIMD=scalar|sse caps setActive too (the
// core-scalar suite runs with DTT_SIMD=scalar, and then the pipeline comparisons have no other
// level to compare; the kernels themselves are still compared through kernels(level)).
std::vector<Level> engineLevels() {
  std::vector<Level> out;
  for (Level l : simdLevels())
    if (dtt::simd::allowed() >= l) out.push_back(l);
  return out;
}

TEST(Simd, ReportsDetectedLevel) {
  std::printf("detected SIMD level: %s, allowed: %s\n", dtt::simd::name(dtt::simd::detected()),
              dtt::simd::name(dtt::simd::allowed()));
  if (simdLevels().size() < 2)
    std::printf("note: this CPU lacks %s; those comparisons are skipped\n",
                dtt::simd::detected() < Level::SSE ? "SSE4.1 and AVX2" : "AVX2");
}

// simd.hpp: 4 when the label's bit is set, 3 when a circular neighbour's is (cv::linemod's scale).
TEST(Simd, ResponseOfMatchesDefinition) {
  for (int label = 0; label < 8; ++label)
    for (int mask = 0; mask < 256; ++mask) {
      // Largest |cos| of the angle between `label` and a set orientation, on a 0-4 scale, rounded down.
      int expected = 0;
      for (int o = 0; o < 8; ++o)
        if (mask & (1 << o))
          expected = std::max(expected, static_cast<int>(std::floor(4 * std::fabs(std::cos((o - label) * CV_PI / 8)) + 1e-9)));
      ASSERT_EQ(dtt::simd::responseOf(label, static_cast<uint8_t>(mask)), expected)
          << "label " << label << " mask " << mask;
    }
  // Circular: orientation 0 and 7 are adjacent (0 and 180 deg are one orientation).
  EXPECT_EQ(dtt::simd::responseOf(0, 1u << 7), 3);
  EXPECT_EQ(dtt::simd::responseOf(7, 1u << 0), 3);
  EXPECT_EQ(dtt::simd::responseOf(3, 1u << 5), 2);
  EXPECT_EQ(dtt::simd::responseOf(1, 1u << 5), 0) << "perpendicular";
  EXPECT_EQ(dtt::simd::responseOf(2, (1u << 6) | (1u << 3)), 3) << "the best set orientation counts";
}

TEST(Simd, ResponsesEqualScalarForAllLengthsAndOffsets) {
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int> byte(0, 255);
  const auto& ref = dtt::simd::kernels(Level::Scalar);
  for (Level lev : simdLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (size_t n = 0; n <= 1000; n += (n < 80 ? 1 : 37)) {
      for (size_t off = 0; off < 3; ++off) {  // unaligned input and output pointers
        std::vector<uint8_t> src(n + off + 1);
        for (auto& v : src) v = static_cast<uint8_t>(byte(rng));
        // Spread bitmasks are sparse in practice; mix in a few with 0, 1 or 2 bits set.
        for (size_t i = 0; i < src.size(); i += 3) src[i] &= static_cast<uint8_t>(byte(rng));
        std::vector<std::vector<uint8_t>> a(8, std::vector<uint8_t>(n + off + 16, 0xAB));
        std::vector<std::vector<uint8_t>> b(8, std::vector<uint8_t>(n + off + 16, 0xAB));
        uint8_t* pa[8];
        uint8_t* pb[8];
        for (int o = 0; o < 8; ++o) { pa[o] = a[o].data() + off; pb[o] = b[o].data() + off; }
        ref.responses(src.data() + off, n, pa);
        k.responses(src.data() + off, n, pb);
        for (int o = 0; o < 8; ++o) {
          ASSERT_EQ(a[o], b[o]) << dtt::simd::name(lev) << " n=" << n << " off=" << off << " o=" << o;
          for (size_t i = 0; i < n; ++i)
            ASSERT_EQ(a[o][off + i], dtt::simd::responseOf(o, src[off + i])) << "scalar differs from definition";
          // Nothing written outside [off, off + n).
          for (size_t i = 0; i < b[o].size(); ++i)
            if (i < off || i >= off + n) {
              ASSERT_EQ(b[o][i], 0xAB) << dtt::simd::name(lev) << " n=" << n << " i=" << i;
            }
        }
      }
    }
  }
}

// sumRowsPadded computes round_up(n, 16) sums from rows readable that far, and writes no further;
// the rows (responses 0..4) are summed in 8-bit chunks of 63 widened to 16 bits.
TEST(Simd, SumRowsPaddedEqualsTheSumsUpToTheNextMultipleOf16) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> resp(0, 4);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (size_t rows : {0, 1, 2, 3, 62, 63, 64, 126, 127, 130, 200, 1000}) {
      for (size_t n : {1, 5, 15, 16, 17, 33, 48, 64, 65, 100, 127, 128, 129, 200, 257}) {
        const size_t m = (n + 15) / 16 * 16, off = (rows + n) % 5;
        std::vector<std::vector<uint8_t>> data(rows, std::vector<uint8_t>(m + off));
        std::vector<const uint8_t*> ptrs;
        for (auto& r : data) {
          for (auto& v : r) v = static_cast<uint8_t>(resp(rng));
          // Every row at the maximum in the first positions: the chunk boundary must not wrap.
          for (size_t i = off; i < std::min(off + 8, r.size()); ++i) r[i] = 4;
          ptrs.push_back(r.data() + off);
        }
        std::vector<uint16_t> want(m + 2, 0xBEEF), b(m + 2, 0xBEEF);
        for (size_t i = 0; i < m; ++i) {
          unsigned v = 0;
          for (size_t r = 0; r < rows; ++r) v += ptrs[r][i];
          want[1 + i] = static_cast<uint16_t>(v);
        }
        // The offset is applied to every row: pass the rows one position early.
        std::vector<const uint8_t*> early;
        for (auto& r : data) early.push_back(r.data() + off - 1);
        if (off == 0) early = ptrs;
        k.sumRowsPadded(b.data() + 1, early.data(), rows, off == 0 ? 0 : 1, n);
        ASSERT_EQ(b, want) << dtt::simd::name(lev) << " rows=" << rows << " n=" << n;
        for (size_t i = 0; i < std::min<size_t>(n, 8); ++i) ASSERT_EQ(b[1 + i], 4 * rows);
      }
    }
  }
}

// sumRowsGated: the exact sum wherever it reaches the gate, some value below the gate elsewhere,
// nothing written past round_up(n, 16); blocks of clutter (low responses) next to blocks that
// reach the gate late, the gate from none to every position.
TEST(Simd, SumRowsGatedIsExactWhereTheSumReachesTheGate) {
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> low(0, 2), high(2, 4);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (size_t rows : {1, 15, 16, 17, 40, 63, 64, 100, 200}) {
      for (size_t n : {1, 17, 64, 100, 128, 200, 300}) {
        const size_t m = (n + 15) / 16 * 16;
        std::vector<std::vector<uint8_t>> data(rows, std::vector<uint8_t>(m));
        std::vector<const uint8_t*> ptrs;
        for (auto& r : data) {
          for (size_t i = 0; i < m; ++i) r[i] = static_cast<uint8_t>((i / 32) % 3 == 1 ? high(rng) : low(rng));
          ptrs.push_back(r.data());
        }
        std::vector<unsigned> exact(m, 0);
        for (size_t i = 0; i < m; ++i)
          for (size_t r = 0; r < rows; ++r) exact[i] += ptrs[r][i];
        for (unsigned gate : {1u, unsigned(rows), unsigned(2 * rows), unsigned(3 * rows), unsigned(4 * rows), 65535u}) {
          std::vector<uint16_t> b(m + 1, 0xBEEF);
          k.sumRowsGated(b.data(), ptrs.data(), rows, 0, n, static_cast<uint16_t>(gate));
          for (size_t i = 0; i < m; ++i) {
            if (exact[i] >= gate) ASSERT_EQ(b[i], exact[i]) << dtt::simd::name(lev) << " rows=" << rows << " n=" << n << " i=" << i;
            else ASSERT_LT(b[i], gate) << dtt::simd::name(lev) << " rows=" << rows << " n=" << n << " i=" << i;
          }
          ASSERT_EQ(b[m], 0xBEEF) << "written past the padded span";
        }
      }
    }
  }
}

// Random spread bitmasks for `feats` rows of `bytes` each, with random labels and the responses
// they give; the first `own` bytes of every row hold the row's own label's bit (all 4s, the worst
// case for 8-bit chunks).
struct SpreadRows {
  std::vector<std::vector<uint8_t>> bits, resp;
  std::vector<uint8_t> labels;
  std::vector<const uint8_t*> pb, pr;
  SpreadRows(std::mt19937& rng, size_t feats, size_t bytes, size_t own)
      : bits(feats, std::vector<uint8_t>(bytes)), resp(bits), labels(feats) {
    std::uniform_int_distribution<int> byte(0, 255), label(0, 7);
    for (size_t r = 0; r < feats; ++r) {
      labels[r] = static_cast<uint8_t>(label(rng));
      for (size_t i = 0; i < bytes; ++i) {
        bits[r][i] = static_cast<uint8_t>(i < own ? 1 << labels[r] : byte(rng));
        resp[r][i] = dtt::simd::responseOf(labels[r], bits[r][i]);
      }
      pb.push_back(bits[r].data());
      pr.push_back(resp[r].data());
    }
  }
};

// sumSpreadWindow16 and sumSpreadWindow8: the window sums of the responses looked up from the
// bitmasks by label, against the sums of the responses themselves.
TEST(Simd, SumSpreadWindowsEqualResponsesSummed) {
  std::mt19937 rng(19);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (size_t feats : {0, 1, 2, 63, 64, 127, 300}) {
      for (size_t rows : {1, 2, 3, 4, 5, 6, 7, 8, 9, 17}) {
        const size_t stride = 37 + rows % 3;  // not a multiple of 16
        const SpreadRows d(rng, feats, stride * rows + 16, 16);
        std::vector<uint16_t> want(16 * rows + 2, 0xBEEF), b16 = want, b8(8 * rows + 2, 0xBEEF);
        for (size_t j = 0; j < rows; ++j)
          for (size_t i = 0; i < 16; ++i) {
            unsigned v = 0;
            for (size_t r = 0; r < feats; ++r) v += d.pr[r][j * stride + i];
            want[1 + 16 * j + i] = static_cast<uint16_t>(v);
          }
        k.sumSpreadWindow16(b16.data() + 1, d.pb.data(), d.labels.data(), feats, stride, rows);
        ASSERT_EQ(b16, want) << dtt::simd::name(lev) << " 16 wide, features=" << feats << " rows=" << rows;
        k.sumSpreadWindow8(b8.data() + 1, d.pb.data(), d.labels.data(), feats, stride, rows);
        for (size_t j = 0; j < rows; ++j)
          for (size_t i = 0; i < 8; ++i)
            ASSERT_EQ(b8[1 + 8 * j + i], want[1 + 16 * j + i])
                << dtt::simd::name(lev) << " 8 wide, features=" << feats << " rows=" << rows << " at " << i << "," << j;
        ASSERT_EQ(b8.front(), 0xBEEF) << "wrote before the window";
        ASSERT_EQ(b8.back(), 0xBEEF) << "wrote past the window";
        for (size_t i = 0; i < 16; ++i) ASSERT_EQ(want[1 + i], 4 * feats) << "the reference";
      }
    }
  }
}

void expectSameMaps(const dtt::FeaturePyramid& a, const dtt::FeaturePyramid& b, const char* what) {
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (size_t l = 0; l < a.levels.size(); ++l)
    for (int o = 0; o < dtt::kNumOrientations; ++o) {
      EXPECT_EQ(cv::norm(a.levels[l].response[o], b.levels[l].response[o], cv::NORM_INF), 0)
          << what << " level " << l << " orientation " << o;
      if (o == 0) {
        EXPECT_EQ(cv::norm(a.levels[l].linear_spread, b.levels[l].linear_spread, cv::NORM_INF), 0)
            << what << " linear spread level " << l;
      }
      if (!a.levels[l].linear[o].empty()) {
        EXPECT_EQ(cv::norm(a.levels[l].linear[o], b.levels[l].linear[o], cv::NORM_INF), 0)
            << what << " linear level " << l << " orientation " << o;
      }
    }
}

bool sameMatch(const dtt::Match& a, const dtt::Match& b) {
  return a.x == b.x && a.y == b.y && a.score == b.score && a.template_id == b.template_id &&
         a.object_id == b.object_id && a.box == b.box;
}

TEST(Simd, WholePipelineGivesIdenticalMatchesOnEveryLevel) {
  LevelGuard guard;
  auto model = std::make_shared<dtt::Model>(dtt::test::arrowModel(90, {-180, 180, 30}, {1, 1, 1}));
  // Odd size, so the SIMD tails are used on every row.
  cv::Mat scene = dtt::test::clutter(cv::Size(333, 251), 5);
  dtt::test::drawArrow(scene, cv::Point2f(120, 110), 60, 1.0f, 90);
  dtt::test::drawArrow(scene, cv::Point2f(250, 170), -95, 1.0f, 90);
  dtt::Matcher matcher(model);
  dtt::MatchOptions opt;
  opt.threshold = 50;  // low, so many candidates are compared

  dtt::simd::setActive(Level::Scalar);
  ASSERT_EQ(dtt::simd::active(), Level::Scalar);
  auto ref_pyr = dtt::buildPyramid(scene, model->params);
  const auto ref = matcher.match(*ref_pyr, opt);
  ASSERT_FALSE(ref.empty()) << "the scene holds two arrows; the scalar path found nothing";
  for (Level lev : engineLevels()) {
    dtt::simd::setActive(lev);
    ASSERT_EQ(dtt::simd::active(), lev);
    auto pyr = dtt::buildPyramid(scene, model->params);
    expectSameMaps(*ref_pyr, *pyr, dtt::simd::name(lev));
    const auto got = matcher.match(*pyr, opt);
    ASSERT_EQ(got.size(), ref.size()) << dtt::simd::name(lev);
    for (size_t i = 0; i < ref.size(); ++i)
      EXPECT_TRUE(sameMatch(ref[i], got[i])) << dtt::simd::name(lev) << " match " << i;
  }
}

// The linearized memories hold, at (dy*T+dx, gy*grid_w+gx), the spread bitmask and (where kept)
// the response at pixel (gx*T+dx, gy*T+dy) of the level, zero past the image. Level 0 of a deeper
// pyramid has no response memories; a single level has both.
TEST(Simd, LinearizedMemoriesHoldEveryPixelsBitmaskAndResponse) {
  LevelGuard guard;
  const cv::Mat scene = dtt::test::clutter(cv::Size(203, 157), 3);  // odd: partial grid cells
  std::vector<Level> levels = engineLevels();
  levels.insert(levels.begin(), Level::Scalar);
  for (const std::vector<int>& Ts : {std::vector<int>{5, 8, 3}, std::vector<int>{4}}) {
    dtt::Params p;
    p.T = Ts;
    for (Level lev : levels) {
      dtt::simd::setActive(lev);
      const auto pyr = dtt::buildPyramid(scene, p);
      for (size_t l = 0; l < pyr->levels.size(); ++l) {
        const dtt::LevelMaps& m = pyr->levels[l];
        const int T = m.T;
        EXPECT_TRUE(m.response[0].empty()) << "the matcher needs no plain response maps";
        const bool responses = l > 0 || Ts.size() == 1;
        ASSERT_EQ(m.linear[0].empty(), !responses) << "level " << l << " of " << Ts.size();
        ASSERT_EQ(m.linear_spread.rows, T * T);
        int nonzero = 0;
        for (int dy = 0; dy < T; ++dy)
          for (int dx = 0; dx < T; ++dx) {
            const uint8_t* bits = m.linearSpreadRow(dx, dy);
            for (int gy = 0; gy <= m.grid_h; ++gy)  // the pad row too
              for (int gx = 0; gx < m.grid_w; ++gx) {
                const int x = gx * T + dx, y = gy * T + dy;
                const bool inside = x < m.size.width && y < m.size.height;
                const int mask = inside ? m.spread.at<uint8_t>(y, x) : 0;
                const size_t at = static_cast<size_t>(gy) * m.grid_w + gx;
                ASSERT_EQ(bits[at], mask) << dtt::simd::name(lev) << " level " << l << " at " << x << "," << y;
                nonzero += mask > 0;
                for (int o = 0; o < dtt::kNumOrientations && responses; ++o)
                  ASSERT_EQ(m.linearRow(o, dx, dy)[at], dtt::simd::responseOf(o, static_cast<uint8_t>(mask)))
                      << dtt::simd::name(lev) << " level " << l << " o " << o << " at " << x << "," << y;
              }
          }
        EXPECT_GT(nonzero, 0) << "clutter has edges on level " << l;
      }
      // The plain bitmask has the padding the window kernels read into.
      const dtt::LevelMaps& m0 = pyr->levels[0];
      EXPECT_TRUE(m0.spread.isContinuous());
      EXPECT_GE(m0.spread.datalimit - m0.spread.data, static_cast<std::ptrdiff_t>(m0.spread.total()) + dtt::kResponsePadding);
    }
  }
}

// sumSpreadRuns8: up to four runs of 8 at their own offsets, each the sum of the responses looked
// up from the rows' bitmasks by label.
TEST(Simd, SumSpreadRuns8EqualsResponsesSummed) {
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> where(0, 40);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (size_t rows : {0, 1, 2, 63, 64, 130}) {
      for (size_t count = 1; count <= 4; ++count) {
        const SpreadRows d(rng, rows, 56, 8);
        size_t off[4] = {0, 0, 0, 0};
        for (size_t c = 1; c < count; ++c) off[c] = static_cast<size_t>(where(rng));  // may overlap
        std::vector<std::vector<uint16_t>> out(4, std::vector<uint16_t>(10, 0xBEEF));
        uint16_t* dst[4] = {out[0].data() + 1, out[1].data() + 1, out[2].data() + 1, out[3].data() + 1};
        k.sumSpreadRuns8(dst, off, count, d.pb.data(), d.labels.data(), rows);
        for (size_t c = 0; c < 4; ++c) {
          std::vector<uint16_t> want(10, 0xBEEF);
          for (size_t i = 0; c < count && i < 8; ++i) {
            unsigned v = 0;
            for (size_t r = 0; r < rows; ++r) v += d.pr[r][off[c] + i];
            want[1 + i] = static_cast<uint16_t>(v);
          }
          ASSERT_EQ(out[c], want) << dtt::simd::name(lev) << " rows=" << rows << " count=" << count << " run " << c;
        }
        if (rows) {
          ASSERT_EQ(out[0][1], 4 * rows);
        }
      }
    }
  }
}

// ---- The matcher's grid scans: every level against the definitions in simd.hpp. ----

// Lengths around the register widths (16 cells, 32 for AVX2) and the 64-bit words.
std::vector<size_t> scanLengths() {
  std::vector<size_t> ns;
  for (size_t n = 0; n <= 70; ++n) ns.push_back(n);
  for (size_t n : {95, 96, 97, 127, 128, 129, 191, 192, 193, 255, 256, 257, 1000}) ns.push_back(n);
  return ns;
}

// The definition of markedRuns, written out here independently of the scalar kernel.
std::vector<dtt::simd::Span> runsOf(const uint8_t* marks, size_t stride, const std::vector<int32_t>& lo,
                                    const std::vector<int32_t>& hi, int y0, int y1, uint8_t value) {
  std::vector<dtt::simd::Span> out;
  for (int y = y0; y <= y1; ++y)
    for (int x = lo[y]; x <= hi[y]; ++x) {
      const bool in = marks[static_cast<size_t>(y) * stride + x] == value;
      const bool after_gap = x == lo[y] || marks[static_cast<size_t>(y) * stride + x - 1] != value;
      if (in && after_gap) out.push_back({y, x, x});
      if (in) out.back().x1 = x;
    }
  return out;
}

bool operator==(const dtt::simd::Span& a, const dtt::simd::Span& b) { return a.y == b.y && a.x0 == b.x0 && a.x1 == b.x1; }

// markedRuns on rows of 1 to 300 stamps: runs of 1 to 40 cells (across the 16- and 32-stamp
// chunks), stamps of other generations between them, extents that cut runs, empty rows; the
// stamps outside the extents and in the padding all current (they must not count). Room: exactly
// what the kernel asks for, a sentinel after it.
TEST(Simd, MarkedRunsMatchesItsDefinition) {
  std::mt19937 rng(23);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (int w : {1, 2, 15, 16, 17, 31, 32, 33, 63, 64, 65, 100, 300})
      for (int density : {0, 1, 2, 3}) {  // runs from none to nearly all
        const int h = 7, pad = 16;
        const uint8_t gen = static_cast<uint8_t>(density * 70 + 1);
        std::vector<uint8_t> buf(static_cast<size_t>(w) * h + 2 * pad, gen);
        uint8_t* marks = buf.data() + pad;
        std::uniform_int_distribution<int> len(1, 40), coin(0, 3);
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w;) {
            const int n = std::min(w - x, len(rng));
            const bool on = coin(rng) < density;
            for (int i = 0; i < n; ++i) marks[y * w + x + i] = static_cast<uint8_t>(on ? gen : gen - 1 - coin(rng));
            x += n;
          }
        std::vector<int32_t> lo(h), hi(h);
        std::uniform_int_distribution<int> col(0, w - 1);
        for (int y = 0; y < h; ++y) {
          lo[y] = y == 0 ? 0 : col(rng);
          hi[y] = y == 0 ? w - 1 : col(rng);  // lo > hi: an empty row
        }
        lo[3] = std::min(lo[3], hi[3]);
        size_t room = 0;
        for (int y = 1; y < h; ++y)
          if (lo[y] <= hi[y]) room += static_cast<size_t>(hi[y] - lo[y] + 2) / 2;
        std::vector<dtt::simd::Span> out(room + 1, dtt::simd::Span{-9, -9, -9});
        const size_t n = k.markedRuns(out.data(), marks, static_cast<size_t>(w), lo.data(), hi.data(), 1, h - 1, gen);
        ASSERT_TRUE(out.back() == (dtt::simd::Span{-9, -9, -9})) << dtt::simd::name(lev) << " wrote past the room";
        ASSERT_LE(n, room);
        out.resize(n);
        const auto want = runsOf(marks, static_cast<size_t>(w), lo, hi, 1, h - 1, gen);
        ASSERT_EQ(out.size(), want.size()) << dtt::simd::name(lev) << " w=" << w << " density=" << density;
        for (size_t i = 0; i < want.size(); ++i)
          ASSERT_TRUE(out[i] == want[i]) << dtt::simd::name(lev) << " w=" << w << " density=" << density << " run " << i;
      }
    // Every other cell stamped: the most runs a row can hold, (hi - lo + 2) / 2.
    std::vector<uint8_t> buf(16 + 33 + 16, 5);
    for (int x = 0; x < 33; ++x) buf[16 + x] = static_cast<uint8_t>(x % 2 ? 4 : 5);
    const std::vector<int32_t> lo = {0}, hi = {32};
    std::vector<dtt::simd::Span> out(17);
    EXPECT_EQ(k.markedRuns(out.data(), buf.data() + 16, 33, lo.data(), hi.data(), 0, 0, 5), 17u) << dtt::simd::name(lev);
    EXPECT_TRUE(out[16] == (dtt::simd::Span{0, 32, 32}));
  }
}

// The definition of cellsAtGate, written out here independently of the scalar kernel.
std::vector<int32_t> gateCells(const uint16_t* v, size_t stride, const std::vector<dtt::simd::Span>& spans,
                               uint16_t thr, bool peaks) {
  std::vector<int32_t> out;
  for (const auto& sp : spans) {
    const uint16_t* row = v + static_cast<size_t>(sp.y) * stride;
    for (int x = sp.x0; x <= sp.x1; ++x) {
      bool p = row[x] >= thr;
      for (int d = 1; peaks && d <= 2; ++d) {
        if (x - d >= sp.x0 && !(row[x] > row[x - d])) p = false;
        if (x + d <= sp.x1 && !(row[x] >= row[x + d])) p = false;
      }
      if (p) {
        out.push_back(x);
        out.push_back(sp.y);
      }
    }
  }
  return out;
}

// Runs the kernel with exactly the room its spans' cells need (checked by a sentinel after it).
std::vector<int32_t> runGate(const dtt::simd::Kernels& k, const uint16_t* v, size_t stride,
                             const std::vector<dtt::simd::Span>& spans, uint16_t thr, bool peaks) {
  size_t cells = 0;
  for (const auto& sp : spans) cells += static_cast<size_t>(sp.x1 - sp.x0 + 1);
  std::vector<int32_t> xy(2 * cells + 1, -12345);
  const size_t found = k.cellsAtGate(xy.data(), v, stride, spans.data(), spans.size(), thr, peaks);
  EXPECT_EQ(xy.back(), -12345) << "wrote past the room for the spans' cells";
  EXPECT_LE(found, cells);
  xy.resize(2 * std::min(found, cells));
  return xy;
}

// cellsAtGate on single spans of every length around the register widths (16, 32) and the 64-cell
// words, then on many spans of a grid, some adjacent (a span's border must hold against the next
// span's cells too). Few distinct values: ties everywhere. The cells around the spans, which the
// kernels may read, score more than any inside: a cell reported or a neighbour compared outside a
// span shows.
TEST(Simd, CellsAtGateMatchesItsDefinition) {
  std::mt19937 rng(29);
  std::uniform_int_distribution<int> score(0, 5);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    const std::string name = dtt::simd::name(lev);
    for (size_t n : scanLengths()) {
      if (n == 0) continue;
      for (int x0 : {0, 5}) {
        std::vector<uint16_t> buf(2 + x0 + n + 32, 60000);
        uint16_t* v = buf.data() + 2;
        for (size_t i = 0; i < n; ++i) v[x0 + i] = static_cast<uint16_t>(score(rng));
        const std::vector<dtt::simd::Span> one = {{0, x0, x0 + static_cast<int>(n) - 1}};
        for (uint16_t thr : {0, 1, 3, 6})
          for (bool peaks : {false, true})
            ASSERT_EQ(runGate(k, v, 0, one, thr, peaks), gateCells(v, 0, one, thr, peaks))
                << name << " n=" << n << " x0=" << x0 << " thr=" << thr << " peaks=" << peaks;
      }
    }
    // A grid of 9 rows of 150 cells, padded like the matcher's; spans of 1 to 70 cells, adjacent
    // ones, rows out of order and a row twice.
    const int w = 150, h = 9, pad = 16;
    std::vector<uint16_t> grid(static_cast<size_t>(w) * h + 2 * pad, 60000);
    uint16_t* v = grid.data() + pad;
    for (int i = 0; i < w * h; ++i) v[i] = static_cast<uint16_t>(score(rng));
    std::vector<dtt::simd::Span> spans;
    std::uniform_int_distribution<int> len(1, 70), gap(0, 3);
    for (int y : {3, 0, 8, 4, 4, 1}) {
      for (int x = gap(rng); x < w;) {
        const int x1 = std::min(w - 1, x + len(rng) - 1);
        spans.push_back({y, x, x1});
        x = x1 + 1 + gap(rng);  // gap 0: the next span starts right after
      }
    }
    for (uint16_t thr : {0, 2, 5})
      for (bool peaks : {false, true})
        ASSERT_EQ(runGate(k, v, w, spans, thr, peaks), gateCells(v, w, spans, thr, peaks))
            << name << " grid thr=" << thr << " peaks=" << peaks;
    // Hand-made: a lone cell (no neighbours in its span), a plateau (only its first cell beats
    // the later ones and is not beaten by earlier ones), peaks 3 apart around a word boundary.
    std::vector<uint16_t> row(2 + 70 + 32, 60000);
    uint16_t* r = row.data() + 2;
    r[0] = 3;
    EXPECT_EQ(runGate(k, r, 0, {{0, 0, 0}}, 3, true), (std::vector<int32_t>{0, 0})) << name;
    EXPECT_TRUE(runGate(k, r, 0, {{0, 0, 0}}, 4, true).empty()) << name << " below the gate";
    for (int i = 0; i < 64; ++i) r[i] = 7;
    EXPECT_EQ(runGate(k, r, 0, {{2, 0, 63}}, 1, true), (std::vector<int32_t>{0, 2})) << name << " plateau of 64";
    EXPECT_EQ(runGate(k, r, 0, {{2, 0, 63}}, 7, false).size(), 128u) << name << " all 64 at the gate";
    for (int i = 0; i < 70; ++i) r[i] = static_cast<uint16_t>(i == 62 ? 9 : i == 65 ? 8 : 1);
    EXPECT_EQ(runGate(k, r, 0, {{1, 0, 69}}, 2, true), (std::vector<int32_t>{62, 1, 65, 1})) << name;
    EXPECT_EQ(runGate(k, r, 0, {{1, 63, 69}}, 2, true), (std::vector<int32_t>{65, 1})) << name << " 62 outside";
    EXPECT_EQ(runGate(k, r, 0, {{1, 64, 69}}, 1, true), (std::vector<int32_t>{65, 1})) << name;
    EXPECT_EQ(runGate(k, r, 0, {{1, 66, 69}}, 1, true), (std::vector<int32_t>{66, 1})) << name << " 65 outside";
  }
}

// The definition of keepPeaks, written out here independently of the scalar kernel.
bool isPeakCell(const dtt::simd::PeakGrid& g, int x, int y) {
  const uint16_t v = g.score[static_cast<size_t>(y) * g.stride + x];
  if (v == 0) return false;
  for (int ny = std::max(0, y - 2); ny <= std::min(g.y_max, y + 2); ++ny)
    for (int nx = std::max(0, x - 2); nx <= std::min(g.x_max, x + 2); ++nx) {
      if (nx == x && ny == y) continue;
      const size_t at = static_cast<size_t>(ny) * g.stride + nx;
      if (g.mark && g.mark[at] != g.gen) continue;
      const uint16_t u = g.score[at];
      const bool earlier = ny < y || (ny == y && nx < x);
      if (u > v || (u == v && earlier)) return false;
    }
  return true;
}

// keepPeaks on grids of 1x1 to 23x9 cells, scores 0..3 (ties everywhere, zeros too), with and
// without marks, the columns past x_max and the padding around holding the largest scores (they
// must not count); every cell of the grid asked, in a shuffled order that must be kept.
TEST(Simd, KeepPeaksMatchesItsDefinition) {
  std::mt19937 rng(31);
  std::uniform_int_distribution<int> score(0, 3), coin(0, 3);
  for (Level lev : allLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (int w : {1, 2, 3, 4, 5, 7, 8, 9, 16, 23})
      for (int h : {1, 2, 3, 5, 9})
        for (int variant = 0; variant < 3; ++variant) {  // dense, marked, marked with spare columns
          const int stride = variant == 2 ? w + 3 : w;
          const size_t cells = static_cast<size_t>(stride) * h, pad = 16;
          std::vector<uint16_t> score_buf(cells + 2 * pad, 65535);
          std::vector<uint8_t> mark_buf(cells + 2 * pad, 7);
          dtt::simd::PeakGrid g;
          g.score = score_buf.data() + pad;
          g.stride = static_cast<size_t>(stride);
          g.x_max = w - 1;
          g.y_max = h - 1;
          g.gen = 7;
          for (int y = 0; y < h; ++y)
            for (int x = 0; x < stride; ++x) {
              const size_t at = static_cast<size_t>(y) * stride + x;
              score_buf[pad + at] = static_cast<uint16_t>(x < w ? score(rng) : 65535);
              mark_buf[pad + at] = static_cast<uint8_t>(coin(rng) ? 7 : 6);  // 6: an older stamp
            }
          if (variant > 0) g.mark = mark_buf.data() + pad;
          std::vector<int32_t> xy;
          for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
              xy.push_back(x);
              xy.push_back(y);
            }
          std::vector<std::pair<int, int>> order;
          for (size_t i = 0; i < xy.size(); i += 2) order.emplace_back(xy[i], xy[i + 1]);
          std::shuffle(order.begin(), order.end(), rng);
          xy.clear();
          std::vector<int32_t> want;
          for (const auto& c : order) {
            xy.push_back(c.first);
            xy.push_back(c.second);
            if (isPeakCell(g, c.first, c.second)) {
              want.push_back(c.first);
              want.push_back(c.second);
            }
          }
          const size_t kept = k.keepPeaks(g, xy.data(), order.size());
          xy.resize(2 * kept);
          ASSERT_EQ(xy, want) << dtt::simd::name(lev) << " grid " << w << "x" << h << " variant " << variant;
        }
    // A plateau: only its first cell in raster order survives; an empty list stays empty.
    std::vector<uint16_t> flat(16 + 6 * 6 + 16, 65535);
    for (size_t i = 16; i < 16 + 36; ++i) flat[i] = 2;
    dtt::simd::PeakGrid g;
    g.score = flat.data() + 16;
    g.stride = 6;
    g.x_max = g.y_max = 5;
    std::vector<int32_t> xy = {3, 3, 0, 0, 5, 5, 1, 0, 0, 1};
    ASSERT_EQ(k.keepPeaks(g, xy.data(), 5), 1u) << dtt::simd::name(lev);
    EXPECT_EQ(xy[0], 0);
    EXPECT_EQ(xy[1], 0) << "every other cell has an earlier neighbour as high";
    EXPECT_EQ(k.keepPeaks(g, xy.data(), 0), 0u);
  }
}

// ---- The gradients' row loops: every level against the scalar build of the same loops. ----

std::vector<int> rowLengths() { return {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 32, 33, 63, 64, 65, 100, 641}; }

// Output buffers with 8 sentinel entries past the row: nothing may be written there.
template <typename T>
std::vector<T> row(int n, T fill) { return std::vector<T>(static_cast<size_t>(n) + 8, fill); }

TEST(Simd, GradientRowsEqualScalar) {
  std::mt19937 rng(37);
  std::uniform_int_distribution<int> grad(-1020, 1020), big(-32767, 32767), byte(0, 255), bin(0, 7), coin(0, 1);
  const auto& ref = dtt::simd::kernels(Level::Scalar);
  for (Level lev : simdLevels()) {
    const auto& k = dtt::simd::kernels(lev);
    for (int n : rowLengths()) {
      const std::string what = std::string(dtt::simd::name(lev)) + " n=" + std::to_string(n);
      // gradientRow3/1: Sobel-range gradients, some at the int16 extremes, channels tied, zero
      // and axis-aligned gradients.
      std::vector<std::vector<int16_t>> g(6, std::vector<int16_t>(n));
      for (auto& c : g)
        for (int x = 0; x < n; ++x) c[x] = static_cast<int16_t>(x % 7 == 3 ? big(rng) : grad(rng));
      for (int x = 0; x < n; ++x) {
        if (x % 5 == 0) { g[2][x] = g[0][x]; g[3][x] = g[1][x]; }
        if (x % 11 == 1) g[4][x] = g[5][x] = 0;
        if (x % 13 == 2) g[1][x] = 0;
        if (x % 17 == 4) g[0][x] = 0;
      }
      auto m0 = row<int32_t>(n, -7), m1 = m0;
      auto b0 = row<uint8_t>(n, 0xcd), b1 = b0;
      ref.gradientRow3(g[0].data(), g[1].data(), g[2].data(), g[3].data(), g[4].data(), g[5].data(), n, m0.data(), b0.data());
      k.gradientRow3(g[0].data(), g[1].data(), g[2].data(), g[3].data(), g[4].data(), g[5].data(), n, m1.data(), b1.data());
      ASSERT_EQ(m1, m0) << "gradientRow3 " << what;
      ASSERT_EQ(b1, b0) << "gradientRow3 " << what;
      ref.gradientRow1(g[0].data(), g[1].data(), n, m0.data(), b0.data());
      k.gradientRow1(g[0].data(), g[1].data(), n, m1.data(), b1.data());
      ASSERT_EQ(m1, m0) << "gradientRow1 " << what;
      ASSERT_EQ(b1, b0) << "gradientRow1 " << what;

      // sobelFlagsRow3/1: random bytes, and rows of 0/255 stripes for the largest gradients.
      std::vector<std::vector<uint8_t>> r(9, std::vector<uint8_t>(n));
      for (size_t c = 0; c < r.size(); ++c)
        for (int x = 0; x < n; ++x) r[c][x] = static_cast<uint8_t>(c % 4 == 1 ? ((x / 2) % 2) * 255 : byte(rng));
      for (int32_t t2 : {-1, 0, 100, 10000, 2147483647}) {
        auto bins0 = row<uint8_t>(n, 0xcd), bins1 = bins0, st0 = bins0, st1 = bins0, v0 = bins0, v1 = bins0;
        ref.sobelFlagsRow3(r[0].data(), r[1].data(), r[2].data(), r[3].data(), r[4].data(), r[5].data(), r[6].data(),
                           r[7].data(), r[8].data(), n, t2, bins0.data(), st0.data(), v0.data());
        k.sobelFlagsRow3(r[0].data(), r[1].data(), r[2].data(), r[3].data(), r[4].data(), r[5].data(), r[6].data(),
                         r[7].data(), r[8].data(), n, t2, bins1.data(), st1.data(), v1.data());
        ASSERT_EQ(bins1, bins0) << "sobelFlagsRow3 " << what << " t2=" << t2;
        ASSERT_EQ(st1, st0) << "sobelFlagsRow3 " << what << " t2=" << t2;
        ASSERT_EQ(v1, v0) << "sobelFlagsRow3 " << what << " t2=" << t2;
        for (int x = 0; x < n; ++x) ASSERT_NE(bins0[x], 0xcd) << "every column written, borders too";
        ref.sobelFlagsRow1(r[0].data(), r[1].data(), r[2].data(), n, t2, bins0.data(), st0.data(), v0.data());
        k.sobelFlagsRow1(r[0].data(), r[1].data(), r[2].data(), n, t2, bins1.data(), st1.data(), v1.data());
        ASSERT_EQ(bins1, bins0) << "sobelFlagsRow1 " << what << " t2=" << t2;
        ASSERT_EQ(st1, st0) << "sobelFlagsRow1 " << what << " t2=" << t2;
        ASSERT_EQ(v1, v0) << "sobelFlagsRow1 " << what << " t2=" << t2;
      }

      // histogramRow and voteRow on bins and voter masks (any non-zero byte votes).
      std::vector<std::vector<uint8_t>> bins(3, std::vector<uint8_t>(n)), voter = bins;
      for (int j = 0; j < 3; ++j)
        for (int x = 0; x < n; ++x) {
          bins[j][x] = static_cast<uint8_t>(x % 3 ? bin(rng) : 2);  // a common bin, so votes reach 5+
          voter[j][x] = static_cast<uint8_t>(coin(rng) || x % 3 == 0 ? (x % 2 ? 255 : 1) : 0);
        }
      std::vector<std::vector<uint32_t>> h(3, row<uint32_t>(n, 0xdeadbeef));
      for (int j = 0; j < 3; ++j) {
        auto got = row<uint32_t>(n, 0xdeadbeef);
        ref.histogramRow(bins[j].data(), voter[j].data(), n, h[j].data());
        k.histogramRow(bins[j].data(), voter[j].data(), n, got.data());
        ASSERT_EQ(got, h[j]) << "histogramRow " << what;
      }
      for (int vote_min = 5; vote_min <= 8; ++vote_min) {
        const uint32_t bias = static_cast<uint32_t>(8 - vote_min) * 0x11111111u;
        auto q0 = row<uint8_t>(n, 0xcd), q1 = q0;
        ref.voteRow(h[0].data(), h[1].data(), h[2].data(), voter[1].data(), n, bias, q0.data());
        k.voteRow(h[0].data(), h[1].data(), h[2].data(), voter[1].data(), n, bias, q1.data());
        ASSERT_EQ(q1, q0) << "voteRow " << what << " vote_min=" << vote_min;
      }
    }
  }
}

// The scalar build of the row loops against their definitions: the squared magnitude and the bin
// of the angle (to the nearest 22.5 deg over 0-180, away from the bin borders), the strongest
// channel; the histogram's nibbles and the vote.
TEST(Simd, ScalarGradientRowsMatchTheirDefinitions) {
  std::mt19937 rng(41);
  std::uniform_int_distribution<int> grad(-1020, 1020), bin(0, 7), coin(0, 1);
  const auto& k = dtt::simd::kernels(Level::Scalar);
  const int n = 2000;
  std::vector<int16_t> gx(n), gy(n), zero(n, 0);
  for (int x = 0; x < n; ++x) {
    gx[x] = static_cast<int16_t>(grad(rng));
    gy[x] = static_cast<int16_t>(grad(rng));
  }
  std::vector<int32_t> m(n);
  std::vector<uint8_t> b(n), b3(n);
  std::vector<int32_t> m3(n);
  k.gradientRow1(gx.data(), gy.data(), n, m.data(), b.data());
  // The same gradient in channel 2 of three, the others zero: channel 2 is the strongest.
  k.gradientRow3(zero.data(), zero.data(), zero.data(), zero.data(), gx.data(), gy.data(), n, m3.data(), b3.data());
  int checked = 0;
  for (int x = 0; x < n; ++x) {
    ASSERT_EQ(m[x], gx[x] * gx[x] + gy[x] * gy[x]);
    ASSERT_EQ(m3[x], m[x]);
    ASSERT_EQ(b3[x], b[x]);
    if (!gx[x] && !gy[x]) continue;
    double deg = std::atan2(gy[x], gx[x]) * 180 / CV_PI;
    deg = std::fmod(deg + 360, 180);  // the orientation, 0..180
    const double pos = (deg + 11.25) / 22.5;
    if (std::fabs(pos - std::round(pos)) < 1e-3) continue;  // on a border: the tangent table decides
    ASSERT_EQ(b[x], static_cast<int>(std::floor(pos)) % 8) << gx[x] << "," << gy[x];
    ++checked;
  }
  EXPECT_GT(checked, n * 9 / 10);

  std::vector<uint8_t> bins(n), voter(n), strong(n);
  for (int x = 0; x < n; ++x) {
    bins[x] = static_cast<uint8_t>(bin(rng) % (x % 4 ? 8 : 2));
    voter[x] = static_cast<uint8_t>(coin(rng) ? 255 : 0);
    strong[x] = static_cast<uint8_t>(coin(rng) ? 255 : 0);
  }
  std::vector<uint32_t> h(n);
  k.histogramRow(bins.data(), voter.data(), n, h.data());
  for (int x = 1; x + 1 < n; ++x) {
    uint32_t want = 0;
    for (int d = -1; d <= 1; ++d) want += voter[x + d] ? 1u << (4 * bins[x + d]) : 0u;
    ASSERT_EQ(h[x], want) << x;
  }
  // Three copies of the row: every count tripled (bins counted twice or three times give 6 or 9).
  for (int vote_min = 5; vote_min <= 8; ++vote_min) {
    std::vector<uint8_t> q(n, 0xcd);
    k.voteRow(h.data(), h.data(), h.data(), strong.data(), n, static_cast<uint32_t>(8 - vote_min) * 0x11111111u, q.data());
    for (int x = 1; x + 1 < n; ++x) {
      int want = 0;
      for (int o = 0; o < 8; ++o)
        if (3 * ((h[x] >> (4 * o)) & 0xf) >= static_cast<unsigned>(vote_min)) want = 1 << o;
      ASSERT_EQ(q[x], strong[x] ? want : 0) << x << " vote_min " << vote_min;
    }
  }
}

// ---- One policy: DTT_SIMD and setActive choose every table the engine calls through. ----

// DTT_SIMD=scalar|sse caps the level (the core-scalar suite runs with scalar); setActive stays
// within the cap, and kernels() is the active level's table.
TEST(Simd, DttSimdAndSetActiveChooseTheTable) {
  LevelGuard guard;
  const char* env = std::getenv("DTT_SIMD");
  const std::string e = env ? env : "";
  Level cap = dtt::simd::detected();
  if (e == "scalar") cap = Level::Scalar;
  if (e == "sse") cap = std::min(cap, Level::SSE);
  EXPECT_EQ(dtt::simd::allowed(), cap) << "DTT_SIMD=" << e;
  EXPECT_EQ(guard.saved, cap) << "the engine starts at the allowed level";
  for (Level l : {Level::AVX2, Level::SSE, Level::Scalar}) {
    dtt::simd::setActive(l);
    EXPECT_EQ(dtt::simd::active(), std::min(l, cap));
    EXPECT_EQ(&dtt::simd::kernels(), &dtt::simd::kernels(std::min(l, cap)));
  }
  // Every table is complete, and the SIMD ones point at other code than the scalar one.
  for (Level l : allLevels()) {
    const auto& k = dtt::simd::kernels(l);
    const void* entries[] = {reinterpret_cast<const void*>(k.sumRowsPadded), reinterpret_cast<const void*>(k.sumRowsGated),
                             reinterpret_cast<const void*>(k.sumSpreadWindow16),
                             reinterpret_cast<const void*>(k.sumSpreadWindow8), reinterpret_cast<const void*>(k.sumSpreadRuns8),
                             reinterpret_cast<const void*>(k.responses), reinterpret_cast<const void*>(k.cellsAtGate),
                             reinterpret_cast<const void*>(k.markedRuns),
                             reinterpret_cast<const void*>(k.keepPeaks), reinterpret_cast<const void*>(k.gradientRow3),
                             reinterpret_cast<const void*>(k.gradientRow1), reinterpret_cast<const void*>(k.sobelFlagsRow3),
                             reinterpret_cast<const void*>(k.sobelFlagsRow1), reinterpret_cast<const void*>(k.histogramRow),
                             reinterpret_cast<const void*>(k.voteRow)};
    static_assert(sizeof(entries) / sizeof(entries[0]) * sizeof(void (*)()) == sizeof(dtt::simd::Kernels),
                  "a new entry: list it here too");
    for (const void* e : entries) EXPECT_NE(e, nullptr) << dtt::simd::name(l);
    if (l != Level::Scalar) {
      const auto& s = dtt::simd::kernels(Level::Scalar);
      EXPECT_NE(k.cellsAtGate, s.cellsAtGate);
      EXPECT_NE(k.keepPeaks, s.keepPeaks);
      EXPECT_NE(k.sobelFlagsRow3, s.sobelFlagsRow3);
      EXPECT_NE(k.voteRow, s.voteRow);
    }
  }
}

// The matcher on every level it can be switched to gives the scalar path's matches, on pyramids
// of one level (level 0 scored densely: the gate row by row and keepPeaks without marks), two and
// three (windows, spans, the neighbour test in the spans and keepPeaks with marks), at a low
// threshold so that many cells reach every gate.
TEST(Simd, MatchingGivesTheScalarMatchesOnEveryPyramidDepth) {
  LevelGuard guard;
  cv::Mat scene = dtt::test::clutter(cv::Size(301, 233), 9);
  dtt::test::drawArrow(scene, cv::Point2f(100, 90), 45, 1.0f, 80);
  dtt::test::drawArrow(scene, cv::Point2f(210, 160), -135, 1.0f, 80);
  for (const std::vector<int>& Ts : {std::vector<int>{4}, std::vector<int>{5, 8}, std::vector<int>{3, 5, 8}}) {
    dtt::Params p;
    p.T = Ts;
    auto model = std::make_shared<dtt::Model>(dtt::test::arrowModel(80, {-180, 180, 45}, {1, 1, 1}, p));
    dtt::Matcher matcher(model);
    for (float threshold : {40.0f, 80.0f}) {
      dtt::MatchOptions opt;
      opt.threshold = threshold;
      dtt::simd::setActive(Level::Scalar);
      const auto ref = matcher.match(*dtt::buildPyramid(scene, p), opt);
      std::printf("%zu levels, threshold %.0f: %zu matches\n", Ts.size(), threshold, ref.size());
      ASSERT_FALSE(ref.empty()) << Ts.size() << " levels: the scalar path found nothing";
      for (Level lev : engineLevels()) {
        dtt::simd::setActive(lev);
        const auto got = matcher.match(*dtt::buildPyramid(scene, p), opt);
        ASSERT_EQ(got.size(), ref.size()) << dtt::simd::name(lev) << ", " << Ts.size() << " levels";
        for (size_t i = 0; i < ref.size(); ++i)
          ASSERT_TRUE(sameMatch(ref[i], got[i])) << dtt::simd::name(lev) << ", " << Ts.size() << " levels, match " << i;
      }
    }
  }
}

}  // namespace
