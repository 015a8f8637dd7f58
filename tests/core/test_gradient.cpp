// Gradients, orientation quantization, majority vote and spreading on hand-made images.
#include "dtt/gradient.hpp"
#include "dtt/simd.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace {

constexpr int kSide = 41;

// A straight anti-aliased step edge through the image centre whose gradient (dark to bright)
// points at `deg` degrees from +x, measured towards +y (image y points down).
cv::Mat edgeImage(double deg, int dark = 50, int bright = 200) {
  cv::Mat img(kSide, kSide, CV_8U);
  const double nx = std::cos(deg * CV_PI / 180), ny = std::sin(deg * CV_PI / 180);
  const double c = (kSide - 1) * 0.5;
  for (int y = 0; y < kSide; ++y)
    for (int x = 0; x < kSide; ++x) {
      const double d = (x - c) * nx + (y - c) * ny;  // signed distance to the edge line
      const double a = std::clamp(0.5 + d, 0.0, 1.0);
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(dark + (bright - dark) * a);
    }
  return img;
}

// The orientation bin found at the image centre (on the edge), -1 when none.
int centreBin(const cv::Mat& img, int blur = 0) {
  cv::Mat q;
  dtt::quantizedOrientations(img, blur, 10.0f, 5, q);
  const uint8_t v = q.at<uint8_t>(kSide / 2, kSide / 2);
  if (!v) return -1;
  EXPECT_EQ(v & (v - 1), 0) << "more than one orientation bit set";
  return __builtin_ctz(v);
}

TEST(Gradient, VerticalEdgeIsBinZeroForBothPolarities) {
  EXPECT_EQ(centreBin(edgeImage(0)), 0) << "dark left, bright right";
  EXPECT_EQ(centreBin(edgeImage(180)), 0) << "bright left, dark right: the same orientation mod 180";
}

TEST(Gradient, HorizontalEdgeIsBinFourForBothPolarities) {
  EXPECT_EQ(centreBin(edgeImage(90)), 4) << "dark top, bright bottom";
  EXPECT_EQ(centreBin(edgeImage(270)), 4) << "bright top, dark bottom";
}

TEST(Gradient, DiagonalEdgesGetTheirBins) {
  EXPECT_EQ(centreBin(edgeImage(45)), 2);
  EXPECT_EQ(centreBin(edgeImage(225)), 2);
  EXPECT_EQ(centreBin(edgeImage(135)), 6);
  EXPECT_EQ(centreBin(edgeImage(315)), 6);
}

TEST(Gradient, WholeEdgeLineIsQuantizedNotOnlyTheCentre) {
  cv::Mat q;
  dtt::quantizedOrientations(edgeImage(0), 0, 10.0f, 5, q);
  // Every row away from the top and bottom border has the edge at the centre column.
  for (int y = 2; y < kSide - 2; ++y) EXPECT_EQ(q.at<uint8_t>(y, kSide / 2), 1) << "row " << y;
  // Flat regions have no orientation.
  EXPECT_EQ(q.at<uint8_t>(kSide / 2, 5), 0);
  EXPECT_EQ(q.at<uint8_t>(kSide / 2, kSide - 6), 0);
}

TEST(Gradient, OrientationIgnoresContrastPolarityAtGenericAngles) {
  // Angles off the bin boundaries: an edge and its inverse must share the bin.
  for (double deg = 5; deg < 180; deg += 12.5) {
    const int a = centreBin(edgeImage(deg)), b = centreBin(edgeImage(deg + 180));
    EXPECT_GE(a, 0) << deg;
    EXPECT_EQ(a, b) << "edge at " << deg << " deg and its inverse";
  }
}

TEST(Gradient, BinsIncreaseWithTheAngle) {
  // Sweeping over 0..180 deg visits the bins in order, each bin over about 22.5 deg.
  int prev = centreBin(edgeImage(1));
  int changes = 0;
  for (double deg = 2; deg < 179; deg += 1) {
    const int b = centreBin(edgeImage(deg));
    ASSERT_GE(b, 0) << deg;
    if (b != prev) {
      EXPECT_EQ(b, (prev + 1) % 8) << "bin jumped from " << prev << " at " << deg << " deg";
      ++changes;
    }
    prev = b;
  }
  EXPECT_GE(changes, 6);
  EXPECT_LE(changes, 8);
}

TEST(Gradient, ColourChannelWithTheLargestGradientWins) {
  // Edge only in the red channel of a BGR image.
  cv::Mat red = edgeImage(0), flat(kSide, kSide, CV_8U, cv::Scalar(120)), bgr;
  cv::merge(std::vector<cv::Mat>{flat, flat, red}, bgr);
  EXPECT_EQ(centreBin(bgr), 0) << "edge in the red channel only";
  // Blue: strong 45 deg edge; red: weak vertical edge. Then the other way round.
  cv::Mat strong45 = edgeImage(45, 30, 230), weak0 = edgeImage(0, 100, 140);
  cv::merge(std::vector<cv::Mat>{strong45, flat, weak0}, bgr);
  EXPECT_EQ(centreBin(bgr), 2) << "strong blue edge must win";
  cv::Mat weak45 = edgeImage(45, 100, 140), strong0 = edgeImage(0, 30, 230);
  cv::merge(std::vector<cv::Mat>{weak45, flat, strong0}, bgr);
  EXPECT_EQ(centreBin(bgr), 0) << "strong red edge must win";
  // Grey input gives the same bins and magnitudes as the same picture in all three channels.
  cv::Mat grey = edgeImage(30), grey3, m1, b1, m3, b3;
  cv::merge(std::vector<cv::Mat>{grey, grey, grey}, grey3);
  dtt::computeGradients(grey, 0, m1, b1);
  dtt::computeGradients(grey3, 0, m3, b3);
  EXPECT_EQ(cv::norm(m1, m3, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(b1, b3, cv::NORM_INF), 0);
}

TEST(Gradient, MagnitudeOfAStepIsTheSobelResponse) {
  // A hard vertical step of height h: 3x3 Sobel gives 4h on the columns beside it.
  cv::Mat img(20, 20, CV_8U, cv::Scalar(50));
  img.colRange(10, 20).setTo(80);
  cv::Mat mag, bins;
  dtt::computeGradients(img, 0, mag, bins);
  EXPECT_FLOAT_EQ(mag.at<float>(10, 9), 120.0f);
  EXPECT_FLOAT_EQ(mag.at<float>(10, 10), 120.0f);
  EXPECT_FLOAT_EQ(mag.at<float>(10, 5), 0.0f);
  EXPECT_EQ(bins.at<uint8_t>(10, 9), 0);
}

TEST(Gradient, VoteRemovesAnIsolatedNoisyPixel) {
  cv::Mat img(31, 31, CV_8U, cv::Scalar(100));
  img.at<uint8_t>(15, 15) = 220;
  cv::Mat q;
  dtt::quantizedOrientations(img, 0, 10.0f, 5, q);
  EXPECT_EQ(cv::countNonZero(q), 0) << "a lone spike has no dominant orientation";
  // Without the vote (1 of 9 suffices) the spike's gradient ring survives: the vote is what removes it.
  dtt::quantizedOrientations(img, 0, 10.0f, 1, q);
  EXPECT_GT(cv::countNonZero(q), 0);
}

// Bins follow cv::linemod (bin k holds the angles within 11.25 deg of 22.5k), so an axis-aligned
// edge sits in the middle of a bin and noise must not split its votes; an edge on a bin boundary
// (11.25 deg) is where the vote may fail, so the test also checks that the bins really moved.
TEST(Gradient, VoteKeepsAnAxisAlignedEdgeWithSomeNoise) {
  auto onEdge = [](double deg) {
    cv::Mat img = edgeImage(deg);
    cv::RNG rng(3);
    cv::Mat noise(img.size(), CV_16S);
    rng.fill(noise, cv::RNG::NORMAL, 0, 3);
    cv::Mat noisy;
    img.convertTo(noisy, CV_16S);
    noisy += noise;
    noisy.convertTo(noisy, CV_8U);
    cv::Mat q;
    dtt::quantizedOrientations(noisy, 0, 10.0f, 5, q);
    int hits = 0;
    for (int y = 2; y < kSide - 2; ++y) {
      // The edge line crosses row y at x = c - (y - c) tan(deg).
      const double c = (kSide - 1) * 0.5;
      const int x = static_cast<int>(std::lround(c - (y - c) * std::tan(deg * CV_PI / 180)));
      bool hit = false;
      for (int dx = -1; dx <= 1; ++dx) hit |= q.at<uint8_t>(y, x + dx) != 0;
      hits += hit;
    }
    return hits;
  };
  EXPECT_GE(onEdge(0), (kSide - 4) * 9 / 10);
  EXPECT_GE(onEdge(22.5), (kSide - 4) * 9 / 10);
  EXPECT_EQ(centreBin(edgeImage(0)), 0);
  EXPECT_EQ(centreBin(edgeImage(90)), 4);
  EXPECT_EQ(centreBin(edgeImage(22.5)), 1);
  EXPECT_EQ(centreBin(edgeImage(5)), 0);
  EXPECT_EQ(centreBin(edgeImage(175)), 0) << "bin 0 wraps round 180 deg";
}

TEST(Gradient, WeakThresholdDropsLowContrastEdges) {
  // Step of 2 grey levels: Sobel magnitude 8 < 10. Step of 10: magnitude 40 > 10.
  for (int step : {2, 10}) {
    cv::Mat img(21, 21, CV_8U, cv::Scalar(100));
    img.colRange(10, 21).setTo(100 + step);
    cv::Mat q, mag, bins, q2;
    dtt::quantizedOrientations(img, 0, 10.0f, 5, q);
    dtt::computeGradients(img, 0, mag, bins);
    dtt::quantize(mag, bins, 10.0f, 5, q2);
    EXPECT_EQ(cv::norm(q, q2, cv::NORM_INF), 0) << "quantize() and quantizedOrientations() disagree";
    if (step == 2) {
      EXPECT_EQ(cv::countNonZero(q), 0);
    } else {
      EXPECT_GT(cv::countNonZero(q.col(10)), 15);
    }
  }
}

// Pixels set in spread(single pixel at p) for one T.
void expectSpreadExtent(int T, int lo, int hi) {
  cv::Mat q(30, 30, CV_8U, cv::Scalar(0));
  const cv::Point p(14, 17);
  q.at<uint8_t>(p) = 1u << 3;
  cv::Mat s;
  dtt::spread(q, T, s);
  // Destination x gets the OR over sources [x - T/2, x + T - 1 - T/2], so a source p reaches
  // destinations [p - (T - 1 - T/2), p + T/2]: T=4 -> [p-1, p+2], T=5 -> [p-2, p+2].
  EXPECT_EQ(cv::countNonZero(s), T * T) << "T=" << T;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 30; ++x) {
      const bool in = x >= p.x + lo && x <= p.x + hi && y >= p.y + lo && y <= p.y + hi;
      ASSERT_EQ(s.at<uint8_t>(y, x), in ? (1u << 3) : 0u) << "T=" << T << " at " << x << "," << y;
    }
}

TEST(Spread, SinglePixelCoversACentredTxTWindow) {
  expectSpreadExtent(4, -1, 2);
  expectSpreadExtent(5, -2, 2);
  expectSpreadExtent(1, 0, 0);
}

TEST(Spread, OrsOverlappingOrientationsAndStaysInsideRows) {
  cv::Mat q(12, 12, CV_8U, cv::Scalar(0));
  q.at<uint8_t>(5, 5) = 1u << 0;
  q.at<uint8_t>(5, 6) = 1u << 6;
  q.at<uint8_t>(3, 11) = 1u << 2;  // last column: must not leak into the first column
  cv::Mat s;
  dtt::spread(q, 5, s);
  EXPECT_EQ(s.at<uint8_t>(5, 5), (1u << 0) | (1u << 6));
  EXPECT_EQ(s.at<uint8_t>(5, 3), 1u << 0);
  EXPECT_EQ(s.at<uint8_t>(5, 8), 1u << 6);
  for (int y = 0; y < 12; ++y) {
    EXPECT_EQ(s.at<uint8_t>(y, 0) & (1u << 2), 0u) << "wrapped into row " << y;
    EXPECT_EQ(s.at<uint8_t>(y, 1) & (1u << 2), 0u);
  }
  EXPECT_EQ(s.at<uint8_t>(1, 9), 1u << 2);
  EXPECT_EQ(s.at<uint8_t>(5, 11), 1u << 2);
}

TEST(Gradient, TinyImagesDoNotCrash) {
  for (cv::Size sz : {cv::Size(1, 1), cv::Size(2, 1), cv::Size(1, 3), cv::Size(3, 3), cv::Size(2, 7)}) {
    cv::Mat img(sz, CV_8UC3, cv::Scalar(10, 200, 30)), q, mag;
    ASSERT_NO_THROW(dtt::quantizedOrientations(img, 5, 10.0f, 5, q, &mag)) << sz;
    EXPECT_EQ(q.size(), sz);
    cv::Mat s;
    ASSERT_NO_THROW(dtt::spread(q, 8, s));
    EXPECT_EQ(s.size(), sz);
  }
  cv::Mat q;
  EXPECT_THROW(dtt::quantizedOrientations(cv::Mat(), 5, 10.0f, 5, q), std::invalid_argument);
  EXPECT_THROW(dtt::quantizedOrientations(cv::Mat(4, 4, CV_32F), 5, 10.0f, 5, q), std::invalid_argument);
}

}  // namespace

namespace {

// Matching quantizes without magnitudes (the masks come straight from the row loop); training
// asks for them. Both must give the same labels, in colour and in grey, at any weak threshold.
TEST(Gradient, QuantizationWithAndWithoutMagnitudesAgrees) {
  cv::Mat img(97, 131, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::circle(img, {60, 50}, 30, cv::Scalar(20, 200, 90), cv::FILLED);
  cv::line(img, {0, 90}, {130, 10}, cv::Scalar(250, 250, 250), 3);
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  for (const cv::Mat& in : {img, grey})
    for (float weak : {0.0f, 10.0f, 10.5f, 80.0f, 1e6f}) {
      cv::Mat fast, slow, mag;
      dtt::quantizedOrientations(in, 3, weak, 5, fast, nullptr);
      dtt::quantizedOrientations(in, 3, weak, 5, slow, &mag);
      EXPECT_EQ(cv::norm(fast, slow, cv::NORM_INF), 0) << "channels " << in.channels() << " weak " << weak;
      EXPECT_EQ(mag.size(), in.size());
    }
}

// The matching path computes its Sobel itself (replicated borders); thin and tiny images, no
// blur and a vote of 1 make every border pixel's bin show in its neighbours' labels.
TEST(Gradient, QuantizationPathsAgreeOnThinImagesAndBorders) {
  cv::RNG rng(5);
  for (const cv::Size size : {cv::Size(3, 3), cv::Size(4, 7), cv::Size(131, 5), cv::Size(3, 97), cv::Size(17, 16)})
    for (int cn : {1, 3}) {
      cv::Mat img(size, CV_8UC(cn));
      rng.fill(img, cv::RNG::UNIFORM, 0, 256);
      for (int blur : {0, 3})
        for (int vote : {1, 5}) {
          cv::Mat fast, slow, mag;
          dtt::quantizedOrientations(img, blur, 10, vote, fast, nullptr);
          dtt::quantizedOrientations(img, blur, 10, vote, slow, &mag);
          EXPECT_EQ(cv::norm(fast, slow, cv::NORM_INF), 0)
              << size << " channels " << cn << " blur " << blur << " vote " << vote;
          if (vote == 1) {
            EXPECT_GT(cv::countNonZero(slow), 0) << size << " random pixels have edges";
          }
        }
    }
}

}  // namespace

namespace {

// The 3x3 majority vote by its definition, from the bins and magnitudes of computeGradients:
// an interior pixel above the weak threshold gets the bin counted most often among its 9
// neighbours with a gradient (the first on ties), when that count reaches vote_min; every vote
// count, 9 (unanimous) included.
TEST(Gradient, VoteMatchesItsDefinitionForEveryVoteCount) {
  cv::Mat img(61, 83, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(img, img, cv::Size(5, 5), 0);  // smoother: neighbourhoods that agree
  cv::line(img, {0, 50}, {82, 5}, cv::Scalar(250, 250, 250), 5);
  cv::rectangle(img, {10, 10, 30, 25}, cv::Scalar(0, 0, 0), cv::FILLED);
  for (int y = 40; y < 58; ++y)  // a ramp: every pixel has the same gradient, so all nine vote alike
    for (int x = 45; x < 80; ++x) img.at<cv::Vec3b>(y, x) = cv::Vec3b::all(static_cast<uint8_t>(3 * x));
  const float weak = 10.5f;
  cv::Mat mag, bins;
  dtt::computeGradients(img, 0, mag, bins);
  for (int vote_min = 1; vote_min <= 9; ++vote_min) {
    cv::Mat fast, slow, m2;
    dtt::quantizedOrientations(img, 0, weak, vote_min, fast, nullptr);
    dtt::quantizedOrientations(img, 0, weak, vote_min, slow, &m2);
    int labelled = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        int want = 0;
        if (x > 0 && y > 0 && x + 1 < img.cols && y + 1 < img.rows && mag.at<float>(y, x) > weak) {
          int counts[8] = {};
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
              if (mag.at<float>(y + dy, x + dx) > 0) ++counts[bins.at<uint8_t>(y + dy, x + dx)];
          int best = 0, label = -1;
          for (int o = 0; o < 8; ++o)
            if (counts[o] > best) { best = counts[o]; label = o; }
          if (best >= vote_min) want = 1 << label;
        }
        labelled += want != 0;
        ASSERT_EQ(slow.at<uint8_t>(y, x), want) << "vote_min " << vote_min << " at " << x << "," << y;
        ASSERT_EQ(fast.at<uint8_t>(y, x), want) << "vote_min " << vote_min << " at " << x << "," << y;
      }
    EXPECT_GT(labelled, 0) << "vote_min " << vote_min;
  }
}

// The row loops are SIMD kernels (simd::Kernels): on every level the engine can be switched to
// (DTT_SIMD caps it), the gradients, bins and labels equal the scalar path's, in colour and grey,
// at odd and tiny sizes, with and without magnitudes, at every vote count.
TEST(Gradient, EveryKernelLevelGivesTheScalarMaps) {
  const dtt::simd::Level saved = dtt::simd::active();
  struct Restore {
    dtt::simd::Level l;
    ~Restore() { dtt::simd::setActive(l); }
  } restore{saved};
  std::vector<dtt::simd::Level> levels;
  for (auto l : {dtt::simd::Level::SSE, dtt::simd::Level::AVX2})
    if (l <= dtt::simd::allowed()) levels.push_back(l);
  cv::RNG rng(13);
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(2, 5), cv::Size(5, 2), cv::Size(3, 3), cv::Size(17, 9),
                              cv::Size(67, 45), cv::Size(203, 31)})
    for (int cn : {1, 3}) {
      cv::Mat img(size, CV_8UC(cn));
      rng.fill(img, cv::RNG::UNIFORM, 0, 256);
      cv::line(img, {0, 0}, {size.width, size.height}, cv::Scalar::all(255), 2);
      auto maps = [&](dtt::simd::Level l, std::vector<cv::Mat>& out) {
        dtt::simd::setActive(l);
        ASSERT_EQ(dtt::simd::active(), l);
        out.clear();
        cv::Mat mag, bins;
        dtt::computeGradients(img, 0, mag, bins);
        out.push_back(mag);
        out.push_back(bins);
        for (int vote : {1, 3, 5, 8, 9})
          for (int blur : {0, 5}) {
            cv::Mat q, q2, m2;
            dtt::quantizedOrientations(img, blur, 10.0f, vote, q, nullptr);
            dtt::quantizedOrientations(img, blur, 10.0f, vote, q2, &m2);
            out.push_back(q);
            out.push_back(q2);
            out.push_back(m2);
          }
      };
      std::vector<cv::Mat> ref, got;
      maps(dtt::simd::Level::Scalar, ref);
      for (auto l : levels) {
        maps(l, got);
        ASSERT_EQ(got.size(), ref.size());
        for (size_t i = 0; i < ref.size(); ++i)
          ASSERT_EQ(cv::norm(got[i], ref[i], cv::NORM_INF), 0)
              << dtt::simd::name(l) << " " << size << " channels " << cn << " map " << i;
      }
    }
}

}  // namespace
