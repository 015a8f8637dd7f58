// Object ranking (dtt/rank.hpp): the crop, the descriptor's checks, the orders the matcher
// follows, and the committed network against PyTorch's own outputs (models/rank).
#include "dtt/rank.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace {

const std::string kRankDir = std::string(DTT_SOURCE_ROOT) + "/models/rank";

fs::path scratchDir() { return fs::temp_directory_path() / ("dtt-test-rank-" + std::to_string(::getpid())); }

std::string scratch(const std::string& name) {
  fs::create_directories(scratchDir());
  return (scratchDir() / name).string();
}

// The scratch folder goes when the tests end, passed or not.
class RemoveScratch : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratchDir(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kRemoveScratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

void writeText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

nlohmann::json committedDescriptor() {
  std::ifstream in(kRankDir + "/lmo-rank.json");
  return nlohmann::json::parse(in);
}

// A copy of the committed descriptor, edited, next to a copy of (or a stand-in for) its network.
std::string editedDescriptor(const std::string& name, const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = committedDescriptor();
  j["network"] = kRankDir + "/" + j["network"].get<std::string>();
  edit(j);
  const std::string p = scratch(name);
  writeText(p, j.dump());
  return p;
}

std::string errorOf(const std::string& path) {
  try {
    dtt::Ranker r(path);
  } catch (const dtt::RankerError& e) {
    return e.what();
  }
  return "";
}

dtt::Model namedModel(const std::vector<std::string>& names) {
  dtt::Model m;
  for (const std::string& n : names) m.addObject(n, "test");
  return m;
}

}  // namespace

TEST(RankingCrop, CentresASquareOfTheContextAndResizesByArea) {
  cv::Mat img(200, 300, CV_8UC3);
  cv::randu(img, 0, 255);
  // Box 40x20 at (100, 50): the square of side 60 centred at (120, 60) is (90, 30, 60, 60).
  const cv::Mat crop = dtt::rankingCrop(img, cv::Rect2d(100, 50, 40, 20), 1.5, 30);
  cv::Mat want;
  cv::resize(img(cv::Rect(90, 30, 60, 60)), want, cv::Size(30, 30), 0, 0, cv::INTER_AREA);
  ASSERT_EQ(crop.size(), cv::Size(30, 30));
  EXPECT_EQ(cv::norm(crop, want, cv::NORM_INF), 0);
}

// rankingCrop has its own area reduction (OpenCV's general one costs as much as a small
// network's pass): it must give cv::resize's pixels exactly, at every ratio, or the networks no
// longer see what they were trained on.
TEST(RankingCrop, AreaReductionEqualsOpenCVsAtEveryRatio) {
  cv::Mat img(480, 640, CV_8UC3);
  cv::randu(img, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);  // smooth and random pixels: both kinds of rounding
  cv::Mat noise(480, 640, CV_8UC3);
  cv::randu(noise, 0, 256);
  img(cv::Rect(0, 0, 320, 480)) = noise(cv::Rect(0, 0, 320, 480)) + 0;
  cv::RNG rng(11);
  int checked = 0;
  for (int side = 1; side <= 400; ++side)
    for (int size : {30, 48, 64, 96}) {
      const int x = rng.uniform(0, 640 - side + 1), y = rng.uniform(0, 480 - side + 1);
      const cv::Mat crop = dtt::rankingCrop(img, cv::Rect2d(x, y, side, side), 1.0, size);
      cv::Mat want;
      cv::resize(img(cv::Rect(x, y, side, side)), want, cv::Size(size, size), 0, 0, cv::INTER_AREA);
      ASSERT_EQ(crop.size(), want.size());
      EXPECT_EQ(cv::norm(crop, want, cv::NORM_INF), 0) << side << " px to " << size;
      ++checked;
    }
  EXPECT_EQ(checked, 1600);
}

TEST(RankingCrop, ReplicatesTheBorderOutsideTheImage) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(10, 20, 30));
  img.col(0).setTo(cv::Scalar(200, 100, 50));
  // A box on the left edge: the square reaches 20 px past it, filled with the edge column.
  const cv::Mat crop = dtt::rankingCrop(img, cv::Rect2d(0, 40, 20, 20), 2.0, 40);
  EXPECT_EQ(crop.at<cv::Vec3b>(20, 0), cv::Vec3b(200, 100, 50));
  EXPECT_EQ(crop.at<cv::Vec3b>(20, 39), cv::Vec3b(10, 20, 30));
  // Entirely outside: each pixel the nearest edge pixel's colour (left of the image: the edge column).
  const cv::Mat far = dtt::rankingCrop(img, cv::Rect2d(500, 500, 10, 10), 1.5, 8);
  EXPECT_EQ(far.at<cv::Vec3b>(4, 4), cv::Vec3b(10, 20, 30));
  const cv::Mat left = dtt::rankingCrop(img, cv::Rect2d(-300, 40, 10, 10), 1.5, 8);
  EXPECT_EQ(left.at<cv::Vec3b>(4, 4), cv::Vec3b(200, 100, 50));
  // Grey input gives a BGR crop; a bad box is refused.
  EXPECT_EQ(dtt::rankingCrop(cv::Mat(50, 50, CV_8U, cv::Scalar(7)), cv::Rect2d(0, 0, 50, 50), 1, 16).type(), CV_8UC3);
  EXPECT_THROW(dtt::rankingCrop(img, cv::Rect2d(0, 0, 0, 5), 1.5, 16), std::invalid_argument);
  EXPECT_THROW(dtt::rankingCrop(cv::Mat(), cv::Rect2d(0, 0, 5, 5), 1.5, 16), std::invalid_argument);
}

TEST(Ranking, TrimKeepsTheBestKAboveTheMinimum) {
  std::vector<dtt::ObjectScore> s = {{"a", 0.1f}, {"b", 0.6f}, {"c", 0.25f}, {"d", 0.05f}};
  auto t = s;
  dtt::trimRanking(t, 0, 0);
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[0].object, "b");
  EXPECT_EQ(t[3].object, "d");
  t = s;
  dtt::trimRanking(t, 2, 0);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1].object, "c");
  t = s;
  dtt::trimRanking(t, 0, 0.2);
  EXPECT_EQ(t.size(), 2u);
  t = s;
  dtt::trimRanking(t, 3, 0.9);
  EXPECT_TRUE(t.empty());
}

TEST(Ranking, OrderSetAndRegionsFollowTheRankings) {
  const dtt::Model m = namedModel({"ape", "can", "cat", "duck"});
  using R = dtt::RegionRanking;
  EXPECT_TRUE(dtt::rankedObjectOrder({}, m, {}).empty()) << "no ranking: the caller's own order";
  // Whole frame: its order, the unlisted after in their own order, unknown names ignored.
  const std::vector<R> whole = {R{cv::Rect2d(), {{"duck", 0.5f}, {"unicorn", 0.3f}, {"can", 0.2f}}}};
  EXPECT_EQ(dtt::rankedObjectOrder(whole, m, {}), (std::vector<int>{3, 1, 0, 2}));
  EXPECT_EQ(dtt::rankedObjectOrder(whole, m, {2, 1}), (std::vector<int>{1, 2})) << "only wanted objects";
  // Regions: each object's best score over them; a whole-frame ranking among them decides alone.
  const std::vector<R> regions = {R{cv::Rect2d(0, 0, 50, 50), {{"cat", 0.7f}, {"ape", 0.2f}}},
                                  R{cv::Rect2d(60, 0, 50, 50), {{"ape", 0.9f}, {"cat", 0.1f}}}};
  EXPECT_EQ(dtt::rankedObjectOrder(regions, m, {}), (std::vector<int>{0, 2, 1, 3}));
  std::vector<R> mixed = regions;
  mixed.push_back(R{cv::Rect2d(), {{"can", 0.4f}}});
  EXPECT_EQ(dtt::rankedObjectOrder(mixed, m, {}).front(), 1);
  EXPECT_EQ(dtt::rankedObjectSet(regions, m, {}), (std::vector<int>{0, 2}));
  EXPECT_EQ(dtt::rankedObjectSet(regions, m, {2, 3}), (std::vector<int>{2}));

  // Matches are kept where a region holding their box centre lists their object.
  auto match = [](int object, cv::Rect box) {
    dtt::Match x;
    x.object_id = object;
    x.box = box;
    return x;
  };
  const std::vector<dtt::Match> ms = {match(2, {10, 10, 20, 20}),   // cat in region 1: kept
                                      match(0, {70, 10, 20, 20}),   // ape in region 2: kept
                                      match(2, {200, 10, 20, 20}),  // cat outside both: dropped
                                      match(3, {10, 10, 20, 20})};  // duck in region 1, not listed: dropped
  const std::vector<dtt::Match> kept = dtt::keepRankedMatches(ms, regions, m);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].object_id, 2);
  EXPECT_EQ(kept[1].object_id, 0);
  EXPECT_EQ(dtt::keepRankedMatches(ms, whole, m).size(), 1u) << "whole frame: every centre counts, only the duck is listed";
}

TEST(Ranker, BadDescriptorsGiveErrorsNamingTheFile) {
  EXPECT_NE(errorOf("/nonexistent/rank.json").find("/nonexistent/rank.json: cannot open"), std::string::npos);
  const std::string garbage = scratch("garbage.json");
  writeText(garbage, "{\"format\": \"dtt-ranker\", ");
  EXPECT_NE(errorOf(garbage).find(garbage + ": not a JSON ranker descriptor"), std::string::npos);
  const std::string model = scratch("model.json");
  writeText(model, "{\"objects\": []}");
  EXPECT_NE(errorOf(model).find("not a ranker descriptor"), std::string::npos);
  struct Case {
    const char* name;
    std::function<void(nlohmann::json&)> edit;
    const char* says;
  };
  const Case cases[] = {
      {"version.json", [](nlohmann::json& j) { j["version"] = 7; }, "unsupported ranker descriptor version"},
      {"size.json", [](nlohmann::json& j) { j["input"]["size"] = -3; }, "\"size\" is"},
      {"std.json", [](nlohmann::json& j) { j["input"]["std"] = {0.2, 0, 0.2}; }, "\"std\" holds a bad value"},
      {"proto.json", [](nlohmann::json& j) { j["objects"][0]["prototype"].erase(0); }, "\"prototype\" must hold"},
      {"twice.json", [](nlohmann::json& j) { j["objects"][1]["name"] = j["objects"][0]["name"]; }, "listed twice"},
      {"zero.json",
       [](nlohmann::json& j) {
         for (auto& v : j["objects"][0]["prototype"]) v = 0.0;
       },
       "the prototype is zero"},
      {"embedding.json",
       [](nlohmann::json& j) {
         j["embedding"] = 3;
         for (auto& o : j["objects"]) o["prototype"] = {1.0, 0.0, 0.0};
       },
       "gives embeddings of"},
      {"nonet.json", [](nlohmann::json& j) { j["network"] = "/nonexistent/net.onnx"; }, "is missing"},
      // Found by fuzz-rank-descriptor: other types where strings are due, doubles beyond float.
      {"format.json", [](nlohmann::json& j) { j["format"] = 5; }, "not a ranker descriptor"},
      {"channels.json", [](nlohmann::json& j) { j["input"]["channels"] = 3; }, "\"input.channels\" must be"},
      {"range.json", [](nlohmann::json& j) { j["objects"][0]["prototype"][0] = 1e300; }, "out of range"},
  };
  for (const Case& c : cases) {
    const std::string p = editedDescriptor(c.name, c.edit);
    EXPECT_NE(errorOf(p).find(c.says), std::string::npos) << c.name << ": " << errorOf(p);
  }
  // A network file that is not ONNX, and one cut in half.
  const std::string junk = scratch("junk.onnx");
  writeText(junk, std::string(5000, 'x'));
  EXPECT_NE(errorOf(editedDescriptor("junk.json", [&](nlohmann::json& j) { j["network"] = junk; })).find(junk),
            std::string::npos);
  std::ifstream in(kRankDir + "/" + committedDescriptor()["network"].get<std::string>(), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string half = scratch("half.onnx");
  writeText(half, bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(errorOf(editedDescriptor("half.json", [&](nlohmann::json& j) { j["network"] = half; })).find(half),
            std::string::npos);
}

// A committed network (models/rank/PREFIX.json) through cv::dnn gives PyTorch's embeddings (the
// training script's reference, PREFIX.check.json) on the committed real crops, and the committed
// accuracy. A network of a smaller input gets the 96 px tiles resized as rankingCrop would.
static void expectCommittedNetworkMatchesPyTorch(const std::string& prefix) {
  SCOPED_TRACE(prefix);
  const dtt::Ranker ranker(kRankDir + "/" + prefix + ".json");
  std::ifstream cf(kRankDir + "/" + prefix + ".check.json");
  ASSERT_TRUE(cf) << "models/rank/" << prefix << ".check.json";
  const nlohmann::json check = nlohmann::json::parse(cf);
  std::ifstream lf(kRankDir + "/lmo-crops.json");
  const nlohmann::json crops = nlohmann::json::parse(lf);
  const cv::Mat mosaic = cv::imread(kRankDir + "/lmo-crops.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(mosaic.empty());
  const int tile = crops["tile"].get<int>();
  const int cols = mosaic.cols / tile;
  std::vector<cv::Mat> tiles;
  std::vector<std::string> truth;
  for (size_t i = 0; i < crops["crops"].size(); ++i) {
    tiles.push_back(mosaic(cv::Rect(static_cast<int>(i % cols) * tile, static_cast<int>(i / cols) * tile, tile, tile)).clone());
    truth.push_back(crops["crops"][i]["object"].get<std::string>());
  }
  ASSERT_EQ(tiles.size(), check["embeddings"].size());
  // The training script cut the tiles; rankingCrop cuts the very same pixels from the frames.
  const std::string data = std::getenv("DTT_DATA") ? std::getenv("DTT_DATA") : DTT_DATA_DEFAULT;
  for (size_t i = 0; i < tiles.size(); ++i) {
    const nlohmann::json& c = crops["crops"][i];
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", c["image_id"].get<int>());
    const cv::Mat frame = cv::imread(data + "/lmo/test/000002/rgb/" + name, cv::IMREAD_COLOR);
    ASSERT_FALSE(frame.empty()) << data << "/lmo/test/000002/rgb/" << name;
    const cv::Rect2d box(c["box"][0].get<double>(), c["box"][1].get<double>(), c["box"][2].get<double>(),
                         c["box"][3].get<double>());
    EXPECT_EQ(cv::norm(dtt::rankingCrop(frame, box, ranker.description().context, tile), tiles[i], cv::NORM_INF), 0)
        << "crop " << i;
  }
  const int input = ranker.description().input_size;
  if (input != tile)
    for (cv::Mat& t : tiles) t = dtt::rankingCrop(t, cv::Rect2d(0, 0, tile, tile), 1.0, input);
  const cv::Mat e = ranker.embed(tiles);
  ASSERT_EQ(e.cols, ranker.description().embedding);
  const double tol = check["tolerance"].get<double>();
  double worst = 0;
  for (int n = 0; n < e.rows; ++n)
    for (int k = 0; k < e.cols; ++k)
      worst = std::max(worst, std::abs(e.at<float>(n, k) - check["embeddings"][n][k].get<double>()));
  EXPECT_LE(worst, tol) << "largest difference from PyTorch's embedding";
  const auto scores = ranker.score(tiles);
  int right = 0;
  double rank_sum = 0;
  for (size_t n = 0; n < tiles.size(); ++n) {
    double sum = 0;
    for (const auto& s : scores[n]) sum += s.score;
    EXPECT_NEAR(sum, 1.0, 1e-4);
    right += scores[n][0].object == truth[n];
    for (size_t r = 0; r < scores[n].size(); ++r)
      if (scores[n][r].object == truth[n]) rank_sum += static_cast<double>(r + 1);
    EXPECT_EQ(scores[n][0].object, check["top1"][n].get<std::string>()) << "crop " << n;
  }
  EXPECT_NEAR(static_cast<double>(right) / tiles.size(), check["accuracy"].get<double>(), 1e-9);
  EXPECT_NEAR(rank_sum / tiles.size(), check["average_rank"].get<double>(), 1e-9);
  // Restricted to two objects, the scores are a softmax over those two.
  const auto two = ranker.score({tiles[0]}, {"duck", truth[0]});
  EXPECT_LE(two[0].size(), 2u);
  EXPECT_EQ(ranker.score({tiles[0]}, {"unicorn"})[0].size(), 0u);
}

TEST(Ranker, CommittedNetworkMatchesPyTorchAndItsAccuracy) { expectCommittedNetworkMatchesPyTorch("lmo-rank"); }
TEST(Ranker, CommittedFastNetworkMatchesPyTorchAndItsAccuracy) { expectCommittedNetworkMatchesPyTorch("lmo-rank-fast"); }
TEST(Ranker, Committed48pxNetworkMatchesPyTorchAndItsAccuracy) { expectCommittedNetworkMatchesPyTorch("lmo-rank-48"); }
