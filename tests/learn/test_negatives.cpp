// The negative pool: windows seen as matching sees a frame, sampled reproducibly, cached by key.
#include "dtt/learn/negatives.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/simd.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace dtt::learn;

namespace {

class Negatives : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("dtt-negatives-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "images");
    fs::create_directories(dir_ / "cache");
    // Clutter: random lines and boxes on noise, three sizes (one larger than max_side).
    const cv::Size sizes[] = {{320, 240}, {200, 300}, {900, 500}};
    for (int i = 0; i < 3; ++i) {
      cv::Mat img(sizes[i], CV_8UC3);
      cv::randu(img, 60, 120);
      std::mt19937 rng(i);
      for (int k = 0; k < 40; ++k)
        cv::line(img, {int(rng() % img.cols), int(rng() % img.rows)}, {int(rng() % img.cols), int(rng() % img.rows)},
                 cv::Scalar(rng() % 256, rng() % 256, rng() % 256), 2);
      cv::imwrite((dir_ / "images" / ("bg" + std::to_string(i) + ".png")).string(), img);
    }
    std::ofstream((dir_ / "images" / "notes.txt").string()) << "not an image, not listed";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string images() const { return (dir_ / "images").string(); }
  std::string cache() const { return (dir_ / "cache").string(); }
  fs::path dir_;
};

NegativeOptions small() {
  NegativeOptions o;
  o.windows = 500;
  o.max_side = 640;
  return o;
}

TEST_F(Negatives, SpreadIsLevelZeroOfTheMatchingPyramid) {
  dtt::Params p;
  p.T = {5, 8};
  const NegativePool pool = buildNegativePool({images()}, p, small());
  ASSERT_EQ(pool.levels(), 2);
  ASSERT_EQ(pool.images(), 3u);
  const cv::Mat img = cv::imread(images() + "/bg0.png", cv::IMREAD_COLOR);
  const auto pyr = dtt::buildPyramid(img, p);
  for (int l = 0; l < 2; ++l) {
    const cv::Mat& want = pyr->levels[l].spread;
    ASSERT_EQ(pool.spread[l][0].size(), want.size()) << "level " << l;
    EXPECT_EQ(cv::countNonZero(pool.spread[l][0] != want), 0) << "level " << l;
  }
  EXPECT_GT(cv::countNonZero(pool.spread[0][0]), 1000) << "clutter has orientations";
  // The large image is shrunk to max_side on its longer side.
  EXPECT_EQ(std::max(pool.spread[0][2].cols, pool.spread[0][2].rows), 640);
}

TEST_F(Negatives, WindowsAreReproducibleAndInsideTheirImages) {
  const dtt::Params p;
  const NegativePool a = buildNegativePool({images()}, p, small()), b = buildNegativePool({images()}, p, small());
  ASSERT_EQ(a.windows.size(), 500u);
  std::vector<int> per_image(3, 0);
  for (size_t k = 0; k < a.windows.size(); ++k) {
    const auto& w = a.windows[k];
    EXPECT_EQ(w.image, b.windows[k].image);
    EXPECT_EQ(w.x, b.windows[k].x);
    EXPECT_EQ(w.y, b.windows[k].y);
    ASSERT_GE(w.image, 0);
    ASSERT_LT(w.image, 3);
    EXPECT_LT(w.x, a.spread[0][w.image].cols);
    EXPECT_LT(w.y, a.spread[0][w.image].rows);
    ++per_image[w.image];
  }
  // Area-weighted: the 640x356 image holds about half the pixels.
  EXPECT_GT(per_image[2], per_image[0]);
  EXPECT_GT(per_image[0], per_image[1] / 2);
  NegativeOptions other = small();
  other.seed = 2;
  const NegativePool c = buildNegativePool({images()}, p, other);
  int same = 0;
  for (size_t k = 0; k < c.windows.size(); ++k) same += c.windows[k].x == a.windows[k].x && c.windows[k].y == a.windows[k].y;
  EXPECT_LT(same, 10);
}

TEST_F(Negatives, AndWindowReadsTheFeatureOrientation) {
  const NegativePool pool = buildNegativePool({images()}, dtt::Params(), small());
  dtt::TemplateLevel t;
  t.width = 30;
  t.height = 20;
  for (int i = 0; i < 8; ++i) t.features.push_back({static_cast<int16_t>(3 * i), static_cast<int16_t>(2 * i), static_cast<uint8_t>(i)});
  std::vector<uint8_t> v(t.features.size());
  for (int l = 0; l < pool.levels(); ++l) {
    int checked = 0;
    for (size_t k = 0; k < pool.windows.size(); ++k) {
      if (!fits(pool, k, l, t.width, t.height)) continue;
      andWindow(pool, k, l, t, v.data());
      const auto& w = pool.windows[k];
      for (size_t i = 0; i < t.features.size(); ++i) {
        const uint8_t m =
            pool.spread[l][w.image].at<uint8_t>((w.y >> l) + t.features[i].y, (w.x >> l) + t.features[i].x);
        EXPECT_EQ(v[i], dtt::simd::responseOf(t.features[i].label, m));
      }
      ++checked;
    }
    EXPECT_GT(checked, l == 0 ? 300 : 100) << "level " << l;
  }
}

TEST_F(Negatives, CacheIsReusedAndRebuiltWhenTheSourcesChangeOrTheFileIsDamaged) {
  const dtt::Params p;
  std::string note;
  const NegativePool built = cachedNegativePool({images()}, p, small(), cache(), nullptr, &note);
  EXPECT_NE(note.find("built and saved"), std::string::npos) << note;
  const NegativePool loaded = cachedNegativePool({images()}, p, small(), cache(), nullptr, &note);
  EXPECT_NE(note.find("loaded"), std::string::npos) << note;
  ASSERT_EQ(loaded.levels(), built.levels());
  ASSERT_EQ(loaded.images(), built.images());
  for (int l = 0; l < built.levels(); ++l)
    for (size_t i = 0; i < built.images(); ++i)
      EXPECT_EQ(cv::countNonZero(loaded.spread[l][i] != built.spread[l][i]), 0);
  ASSERT_EQ(loaded.windows.size(), built.windows.size());
  EXPECT_EQ(loaded.windows.back().x, built.windows.back().x);
  EXPECT_EQ(loaded.names, built.names);
  // Other parameters: another key, another file.
  dtt::Params q;
  q.T = {6, 8};
  cachedNegativePool({images()}, q, small(), cache(), nullptr, &note);
  EXPECT_NE(note.find("built"), std::string::npos) << note;
  EXPECT_EQ(std::distance(fs::directory_iterator(cache()), fs::directory_iterator()), 2);
  // A damaged cache file is rebuilt, and the rebuilt pool is the same.
  for (const auto& e : fs::directory_iterator(cache())) {
    std::fstream f(e.path(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    f.put('Z');
  }
  const NegativePool again = cachedNegativePool({images()}, p, small(), cache(), nullptr, &note);
  EXPECT_NE(note.find("rebuilt"), std::string::npos) << note;
  EXPECT_EQ(again.windows.size(), built.windows.size());
  // Changing a source's bytes changes the key.
  cv::Mat img = cv::imread(images() + "/bg1.png");
  img.at<cv::Vec3b>(0, 0) = cv::Vec3b(1, 2, 3);
  cv::imwrite(images() + "/bg1.png", img);
  const NegativePool changed = cachedNegativePool({images()}, p, small(), cache(), nullptr, &note);
  EXPECT_NE(changed.key, built.key);
  EXPECT_NE(note.find("built and saved"), std::string::npos) << note;
}

TEST_F(Negatives, DamagedPoolFilesAreRefusedByName) {
  const std::string path = cache() + "/p.pool";
  saveNegativePool(buildNegativePool({images()}, dtt::Params(), small()), path);
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t cut : {size_t(0), size_t(10), good.size() / 2, good.size() - 1}) {
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(good.data(), static_cast<std::streamsize>(cut));
    try {
      loadNegativePool(path);
      ADD_FAILURE() << "a pool cut at " << cut << " bytes loaded";
    } catch (const NegativeError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

TEST_F(Negatives, MissingOrEmptySourcesAreClearErrors) {
  try {
    buildNegativePool({images() + "/absent"}, dtt::Params(), small());
    ADD_FAILURE() << "a missing folder was accepted";
  } catch (const NegativeError& e) {
    EXPECT_NE(std::string(e.what()).find("absent"), std::string::npos) << e.what();
  }
  fs::create_directories(dir_ / "empty");
  EXPECT_THROW(buildNegativePool({(dir_ / "empty").string()}, dtt::Params(), small()), NegativeError);
  std::ofstream((dir_ / "empty" / "broken.png").string()) << "not a png";
  EXPECT_THROW(buildNegativePool({(dir_ / "empty").string()}, dtt::Params(), small()), NegativeError);
}

// The default pool: opencv-doc's photos and videos (installed by scripts/setup.sh).
TEST(NegativesDefault, OpencvDocGivesAboutAHundredImagesAndTenThousandWindows) {
  const NegativePool pool = buildNegativePool({defaultNegativeFolder()}, dtt::Params());
  EXPECT_GE(pool.images(), 90u);
  EXPECT_LE(pool.images(), 100u);
  EXPECT_EQ(pool.windows.size(), 10000u);
  int frames = 0;
  for (const std::string& n : pool.names) frames += n.find(".avi#") != std::string::npos;
  EXPECT_GE(frames, 16) << "video frames are part of the pool";
}

}  // namespace
