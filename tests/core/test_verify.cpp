// Verification of detections by the object ranker (dtt/verify.hpp), on the committed network and
// its real LM-O crops (models/rank): the detection of the object the network sees keeps its
// score, one of an object it rules out falls behind, unknown objects are left alone.
#include "dtt/verify.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>
#include <limits>

namespace {

const std::string kRankDir = std::string(DTT_SOURCE_ROOT) + "/models/rank";

struct Crops {
  std::vector<cv::Mat> tiles;
  std::vector<std::string> truth;
  nlohmann::json check;
};

Crops committedCrops() {
  Crops c;
  std::ifstream cf(kRankDir + "/lmo-rank.check.json");
  c.check = nlohmann::json::parse(cf);
  std::ifstream lf(kRankDir + "/lmo-crops.json");
  const nlohmann::json crops = nlohmann::json::parse(lf);
  const cv::Mat mosaic = cv::imread(kRankDir + "/lmo-crops.png", cv::IMREAD_COLOR);
  const int tile = crops["tile"].get<int>();
  const int cols = mosaic.cols / tile;
  for (size_t i = 0; i < crops["crops"].size(); ++i) {
    c.tiles.push_back(mosaic(cv::Rect(static_cast<int>(i % cols) * tile, static_cast<int>(i / cols) * tile, tile, tile)).clone());
    c.truth.push_back(crops["crops"][i]["object"].get<std::string>());
  }
  return c;
}

dtt::Match matchOf(int object, float score, cv::Rect box) {
  dtt::Match m;
  m.object_id = object;
  m.score = score;
  m.box = box;
  m.x = box.x;
  m.y = box.y;
  return m;
}

}  // namespace

TEST(Verify, RescoresByTheRankersProbabilityOfEachDetectionsObject) {
  const dtt::Ranker ranker(kRankDir + "/lmo-rank.json");
  const Crops c = committedCrops();
  ASSERT_FALSE(c.tiles.empty());
  const std::vector<std::string>& names = ranker.description().objects;
  dtt::Model model;
  for (const std::string& n : names) model.addObject(n, "test");
  const int unicorn = model.addObject("unicorn", "test");
  // A crop the network gets right, and the object it gives the least to.
  size_t pick = c.tiles.size();
  for (size_t i = 0; i < c.tiles.size() && pick == c.tiles.size(); ++i)
    if (c.check["top1"][i].get<std::string>() == c.truth[i]) pick = i;
  ASSERT_LT(pick, c.tiles.size());
  const auto& probs = c.check["scores"][pick];
  size_t truth = 0, worst = 0;
  for (size_t k = 0; k < names.size(); ++k) {
    if (names[k] == c.truth[pick]) truth = k;
    if (probs[k].get<double>() < probs[worst].get<double>()) worst = k;
  }
  ASSERT_NE(truth, worst);
  // The tile is the frame: the 64 x 64 box in its middle crops (context 1.5) exactly the tile.
  const cv::Mat frame = c.tiles[pick];
  const cv::Rect box(16, 16, 64, 64);
  const std::vector<dtt::Match> in = {matchOf(static_cast<int>(worst), 92, box), matchOf(unicorn, 91, box),
                                      matchOf(static_cast<int>(truth), 90, box)};
  dtt::VerifyOptions o;
  dtt::VerifyStats st;
  const auto out = dtt::verifyByRanking(in, model, ranker, frame, o, &st);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(st.crops, 2);
  EXPECT_EQ(st.skipped, 1);
  EXPECT_EQ(st.dropped, 0);
  const double p_truth = probs[truth].get<double>(), p_worst = probs[worst].get<double>();
  // Best first: the unknown object unchanged, then the one the network sees, then the one it rules out.
  EXPECT_EQ(out[0].object_id, unicorn);
  EXPECT_FLOAT_EQ(out[0].score, 91.f);
  EXPECT_EQ(out[1].object_id, static_cast<int>(truth));
  EXPECT_NEAR(out[1].score, 90 + o.weight * std::log(p_truth), 1e-2);
  EXPECT_EQ(out[2].object_id, static_cast<int>(worst));
  EXPECT_NEAR(out[2].score, 92 + o.weight * std::log(std::max(p_worst, o.floor)), 1e-2);
  EXPECT_LT(out[2].score, out[1].score);

  // A threshold drops what falls below it; the floor caps the penalty.
  o.threshold = 89;
  o.floor = 0.5;
  const auto kept = dtt::verifyByRanking(in, model, ranker, frame, o, &st);
  EXPECT_EQ(st.dropped, p_truth >= 0.5 ? 0 : 1) << "the truth's penalty is at most 2 ln 2 = 1.39 points";
  for (const dtt::Match& m : kept) EXPECT_GE(m.score, 89.f);
  for (const dtt::Match& m : kept)
    if (m.object_id == static_cast<int>(worst)) {
      EXPECT_NEAR(m.score, 92 + 2 * std::log(0.5), 1e-2);  // floored
    }

  // Weight 0 changes nothing but the order (best first).
  o = dtt::VerifyOptions();
  o.weight = 0;
  const auto same = dtt::verifyByRanking(in, model, ranker, frame, o);
  ASSERT_EQ(same.size(), 3u);
  EXPECT_FLOAT_EQ(same[0].score, 92.f);
  EXPECT_FLOAT_EQ(same[2].score, 90.f);
  // Grey frames go through too.
  cv::Mat grey;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(dtt::verifyByRanking(in, model, ranker, grey).size(), 3u);
  EXPECT_TRUE(dtt::verifyByRanking({}, model, ranker, frame).empty());
}

TEST(Verify, BadOptionsAndEmptyFramesAreRefused) {
  const dtt::Ranker ranker(kRankDir + "/lmo-rank.json");
  dtt::Model model;
  model.addObject("ape", "test");
  const cv::Mat frame(96, 96, CV_8UC3, cv::Scalar(80, 90, 100));
  const std::vector<dtt::Match> in = {matchOf(0, 90, cv::Rect(16, 16, 64, 64))};
  auto refused = [&](dtt::VerifyOptions o) {
    try {
      dtt::verifyByRanking(in, model, ranker, frame, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  dtt::VerifyOptions o;
  o.weight = -1;
  EXPECT_NE(refused(o).find("weight"), std::string::npos);
  o.weight = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refused(o).find("weight"), std::string::npos);
  o = dtt::VerifyOptions();
  o.floor = 0;
  EXPECT_NE(refused(o).find("floor"), std::string::npos);
  o = dtt::VerifyOptions();
  o.threshold = 101;
  EXPECT_NE(refused(o).find("threshold"), std::string::npos);
  EXPECT_THROW(dtt::verifyByRanking(in, model, ranker, cv::Mat()), std::invalid_argument);
}
