// The SSE and AVX2 kernels equal the scalar reference, result for result, and so does the pipeline.
#include "dtt/matcher.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/simd.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include <random>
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

TEST(Simd, ReportsDetectedLevel) {
  std::printf("detected SIMD level: %s\n", dtt::simd::name(dtt::simd::detected()));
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
  auto model = std::make_shared<dtt::Model>(dtt::test::arrowModel(90, "-180:180:30", "1"));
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
  for (Level lev : simdLevels()) {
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
  const std::vector<Level> levels = allLevels();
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

}  // namespace
