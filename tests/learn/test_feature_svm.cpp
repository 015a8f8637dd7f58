// DTT feature selection: the SVM keeps the features that tell the template from clutter.
#include "dtt/learn/feature_svm.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <array>
#include <filesystem>
#include <random>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace dtt::learn;

namespace {

// Clutter with a known distractor: dense parallel stripes (one orientation everywhere) and a
// little noise, so that one orientation fills the negatives and the others rarely appear.
std::string stripedBackgrounds() {
  const fs::path dir = fs::temp_directory_path() / ("dtt-svm-" + std::to_string(getpid()));
  fs::create_directories(dir);
  for (int i = 0; i < 3; ++i) {
    cv::Mat img(240, 320, CV_8UC3, cv::Scalar(128, 128, 128));
    for (int y = 2 + i; y < img.rows; y += 6) cv::line(img, {0, y}, {img.cols - 1, y}, cv::Scalar::all(30), 2);
    cv::Mat noise(img.size(), CV_8UC3);
    cv::randn(noise, 0, 6);
    img += noise;
    cv::imwrite((dir / ("stripes" + std::to_string(i) + ".png")).string(), img);
  }
  return dir.string();
}

// The orientation label that fills most of the pool, and the one that fills least.
std::pair<int, int> commonAndRareLabels(const NegativePool& pool) {
  std::array<double, 8> count{};
  for (const cv::Mat& s : pool.spread[0])
    for (int y = 0; y < s.rows; ++y)
      for (int x = 0; x < s.cols; ++x)
        for (int l = 0; l < 8; ++l) count[l] += (s.at<uint8_t>(y, x) >> l) & 1;
  const int common = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
  const int rare = static_cast<int>(std::min_element(count.begin(), count.end()) - count.begin());
  return {common, rare};
}

TEST(FeatureSvm, DropsTheFeaturesThatFireOnTheNegatives) {
  const std::string dir = stripedBackgrounds();
  dtt::Params p;
  p.T = {4};
  NegativeOptions no;
  no.windows = 2000;
  const NegativePool pool = buildNegativePool({dir}, p, no);
  fs::remove_all(dir);
  const auto [common, rare] = commonAndRareLabels(pool);
  ASSERT_NE(common, rare);
  // A template of 40 features: every other one has the distractor's orientation.
  dtt::TemplateLevel t;
  t.width = 60;
  t.height = 50;
  std::mt19937 rng(3);
  for (int i = 0; i < 40; ++i)
    t.features.push_back({static_cast<int16_t>(rng() % 60), static_cast<int16_t>(rng() % 50),
                          static_cast<uint8_t>(i % 2 ? common : rare)});
  // Neighbours: the template shifted by a pixel, ANDed with it.
  std::vector<std::vector<uint8_t>> positives;
  for (cv::Point d : {cv::Point(1, 0), cv::Point(0, 1), cv::Point(-1, 1)})
    positives.push_back(andTemplates(t, t, d, 4));
  FeatureSvmOptions o;
  o.keep = 20;
  const FeatureSvmResult r = selectByFeatureSvm(t, positives, pool, o);
  EXPECT_EQ(r.positives, 4);
  EXPECT_EQ(r.negatives, 300);
  ASSERT_FALSE(r.kept.empty());
  int distractors = 0;
  for (int i : r.kept) distractors += t.features[i].label == common;
  EXPECT_LE(distractors, static_cast<int>(r.kept.size()) / 5) << "most kept features are not the clutter's";
  double w_common = 0, w_rare = 0;
  for (size_t i = 0; i < t.features.size(); ++i) (t.features[i].label == common ? w_common : w_rare) += r.weights[i];
  EXPECT_LT(w_common, w_rare);
  EXPECT_GT(r.negative_fill_before, 0.3) << "half the template is the distractor";
  EXPECT_LT(r.negative_fill_after, r.negative_fill_before / 2) << "selection halves how much clutter fills it";
  const dtt::TemplateLevel kept = keepFeatures(t, r.kept);
  EXPECT_EQ(kept.features.size(), r.kept.size());
  EXPECT_EQ(kept.width, t.width);
}

TEST(FeatureSvm, AndTemplatesScoresTheNeighbourAsMatchingWould) {
  dtt::TemplateLevel a;
  a.width = a.height = 40;
  a.features = {{10, 10, 2}, {20, 20, 5}, {30, 5, 1}, {5, 30, 7}};
  float sim = 0;
  EXPECT_EQ(andTemplates(a, a, {0, 0}, 4, &sim), (std::vector<uint8_t>{4, 4, 4, 4}));
  EXPECT_FLOAT_EQ(sim, 100);
  // Shifted by 3 px: the best shift within the spread finds it whole.
  dtt::TemplateLevel b = a;
  for (auto& f : b.features) f.x = static_cast<int16_t>(f.x + 3);
  EXPECT_EQ(andTemplates(a, b, {0, 0}, 4, &sim), (std::vector<uint8_t>{4, 4, 4, 4}));
  EXPECT_FLOAT_EQ(sim, 100);
  // One orientation bin off everywhere: 3 of 4 per feature (LINE-2D's table), 75 %.
  dtt::TemplateLevel c = a;
  for (auto& f : c.features) f.label = static_cast<uint8_t>((f.label + 1) % 8);
  EXPECT_EQ(andTemplates(a, c, {0, 0}, 4, &sim), (std::vector<uint8_t>{3, 3, 3, 3}));
  EXPECT_FLOAT_EQ(sim, 75);
  // Nothing there: zeros.
  dtt::TemplateLevel empty = a;
  empty.features.clear();
  EXPECT_EQ(andTemplates(a, empty, {0, 0}, 4, &sim), (std::vector<uint8_t>{0, 0, 0, 0}));
  EXPECT_FLOAT_EQ(sim, 0);
}

TEST(FeatureSvm, BadInputIsRefused) {
  NegativePool empty;
  dtt::TemplateLevel t;
  t.width = t.height = 10;
  EXPECT_THROW(selectByFeatureSvm(t, {}, empty), std::invalid_argument);
  t.features = {{1, 1, 0}};
  EXPECT_THROW(selectByFeatureSvm(t, {}, empty), std::invalid_argument);
  NegativePool tiny;
  tiny.spread = {{cv::Mat(5, 5, CV_8U, cv::Scalar(1))}};
  tiny.windows.push_back({0, 0, 0});
  EXPECT_THROW(selectByFeatureSvm(t, {}, tiny), std::invalid_argument) << "the template fits no window";
  t.width = t.height = 3;
  EXPECT_THROW(selectByFeatureSvm(t, {{1, 0}}, tiny), std::invalid_argument) << "a positive of the wrong size";
}

}  // namespace
