// DTT over a whole object: fewer, more telling features; the object is still found, clutter
// scores drop.
#include "../core/synthetic.hpp"
#include "dtt/learn/dtt_train.hpp"
#include "dtt/learn/view_positives.hpp"
#include "dtt/matcher.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace dtt;

namespace {

// Clutter with a systematic distractor: the synthetic scenes' clutter crossed by dense diagonal
// stripes, which give one orientation almost everywhere.
cv::Mat stripedClutter(unsigned seed) {
  cv::Mat img = test::clutter({320, 240}, seed);
  for (int k = -240 + static_cast<int>(seed % 5); k < 320; k += 7)
    cv::line(img, {k, 0}, {k + 240, 240}, cv::Scalar::all(40), 2);
  return img;
}

// Negatives: striped clutter (none holds an arrow).
learn::NegativePool clutterPool(const Params& p, const std::string& dir) {
  fs::create_directories(dir);
  for (unsigned i = 0; i < 4; ++i) cv::imwrite(dir + "/clutter" + std::to_string(i) + ".png", stripedClutter(100 + i));
  learn::NegativeOptions o;
  o.windows = 3000;
  return learn::buildNegativePool({dir}, p, o);
}

// What the pass does to a model: at most R features a level, chosen where clutter scores low.
// (Whether that finds objects better is for bench/lmo to say; docs/DTT.md has what was measured.)
TEST(DttRefine, KeepsAtMostRFeaturesWhereClutterScoresLow) {
  const Params params;  // T {4, 8}
  Model model = test::arrowModel(80, {-60, 60, 10}, {1, 1, 1}, params, 126);  // twice the usual candidates
  const std::string dir = (fs::temp_directory_path() / ("dtt-refine-" + std::to_string(getpid()))).string();
  const learn::NegativePool pool = clutterPool(params, dir);
  fs::remove_all(dir);
  const Model before = model;
  learn::DttOptions o;
  o.keep = 63;
  int last = 0;
  const learn::DttStats st = learn::dttRefine(model, 0, pool, o, [&](int done, int) { last = std::max(last, done); });
  EXPECT_EQ(st.templates, static_cast<int>(model.templates.size()));
  EXPECT_EQ(last, st.templates);
  EXPECT_LT(st.features_after, st.features_before);
  EXPECT_LT(st.fill_after, st.fill_before * 0.8) << "the kept features score lower on clutter";
  EXPECT_GT(st.ms_per_template, 0.0);
  ASSERT_EQ(model.templates.size(), before.templates.size());
  for (size_t k = 0; k < model.templates.size(); ++k)
    for (size_t l = 0; l < model.templates[k].levels.size(); ++l) {
      const auto& now = model.templates[k].levels[l].features;
      const auto& was = before.templates[k].levels[l].features;
      EXPECT_LE(now.size(), 63u);
      EXPECT_GE(now.size(), std::min<size_t>(8, was.size()));
      for (const Feature& f : now)  // a subset of the candidates, never new features
        EXPECT_TRUE(std::any_of(was.begin(), was.end(), [&](const Feature& g) {
          return g.x == f.x && g.y == f.y && g.label == f.label;
        }));
    }
}

TEST(DttRefine, RefusesAPoolOfOtherParameters) {
  Params p;
  Model model = test::arrowModel(80, {0, 0, 1}, {1, 1, 1}, p);
  Params other;
  other.T = {5, 8};
  const std::string dir = (fs::temp_directory_path() / ("dtt-refine-p-" + std::to_string(getpid()))).string();
  const learn::NegativePool pool = clutterPool(other, dir);
  fs::remove_all(dir);
  EXPECT_THROW(learn::dttRefine(model, 0, pool), std::invalid_argument);
  EXPECT_THROW(learn::dttRefine(model, 5, pool), std::invalid_argument);
}

}  // namespace

// Positives from the training views (jittered, pasted on clutter): the refined templates keep the
// features that survive on the object, so it is still found on striped clutter, while clutter
// alone scores lower than on plain LINE-2D templates of as many features.
TEST(DttRefine, ViewPositivesKeepTheObjectAndLowerClutter) {
  const Params params;
  const std::string dir = (fs::temp_directory_path() / ("dtt-views-" + std::to_string(getpid()))).string();
  const learn::NegativePool pool = clutterPool(params, dir);
  fs::remove_all(dir);
  std::vector<cv::Mat> backgrounds;
  for (unsigned i = 0; i < 4; ++i) backgrounds.push_back(stripedClutter(200 + i));
  Model refined_model;
  refined_model.params = params;
  const int obj = refined_model.addObject("arrow");
  TrainOptions opt;
  opt.rotations = {-60, 60, 10};
  opt.features.num_features = 126;
  learn::DttOptions o;
  o.keep = 63;
  int refined = 0;
  opt.refine = [&](Template& t, const cv::Mat& view, const cv::Mat& mask, cv::Point origin0) {
    const auto pos = learn::viewPositives(t, view, mask, origin0, params, backgrounds);
    if (!learn::dttRefineTemplate(t, pos, pool, params, o).kept.empty()) ++refined;
  };
  const auto v = test::arrowTrainView(80);
  trainFromImage(refined_model, obj, v.image, v.mask, opt);
  EXPECT_GT(refined, 0);
  const auto refined_ptr = std::make_shared<const Model>(refined_model);
  const auto plain = std::make_shared<const Model>(test::arrowModel(80, {-60, 60, 10}, {1, 1, 1}, params, 63));
  auto best = [](const std::shared_ptr<const Model>& m, const cv::Mat& img) {
    MatchOptions mo;
    mo.threshold = 40;
    const auto ms = Matcher(m).detect(img, mo);
    return ms.empty() ? 0.0f : ms.front().score;
  };
  cv::Mat scene = stripedClutter(7);
  test::drawArrow(scene, {160, 120}, 20, 1, 80);
  double clutter_plain = 0, clutter_refined = 0;
  for (unsigned seed = 9; seed < 15; ++seed) {
    clutter_plain += best(plain, stripedClutter(seed));
    clutter_refined += best(refined_ptr, stripedClutter(seed));
  }
  std::printf("object: plain %.1f, DTT %.1f; best clutter score, mean of 6: plain %.1f, DTT %.1f\n",
              best(plain, scene), best(refined_ptr, scene), clutter_plain / 6, clutter_refined / 6);
  EXPECT_GE(best(refined_ptr, scene), best(plain, scene) - 3.0f) << "the object scores as high as before";
  EXPECT_LT(clutter_refined, clutter_plain - 3.0 * 6) << "clutter scores lower";
}

// dtt-train --method dtt: learns, keeps at most --features a level, says what it did; bad method
// flags are usage errors.
TEST(DttTrainTool, MethodDttLearnsAndRefines) {
  const std::string tool = std::string(DTT_BUILD_ROOT) + "/tools/dtt-train/dtt-train";
  const std::string dir = (fs::temp_directory_path() / ("dtt-tool-" + std::to_string(getpid()))).string();
  fs::create_directories(dir + "/neg");
  for (unsigned i = 0; i < 3; ++i) {
    cv::Mat big;
    cv::resize(stripedClutter(300 + i), big, {640, 480});
    cv::imwrite(dir + "/neg/c" + std::to_string(i) + ".png", big);
  }
  const std::string common = tool + " --image " + std::string(DTT_SOURCE_ROOT) +
                             "/examples/data/pin/train.png --auto-mask --name pin --rotations 0:90:30 --features 40 "
                             "--overwrite --output " + dir + "/pin.dtt";
  const std::string run = common + " --method dtt --negatives " + dir + "/neg --cache " + dir + "/cache 2> " + dir + "/log";
  ASSERT_EQ(std::system(run.c_str()), 0) << run;
  std::ifstream log(dir + "/log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("negative pool: 3 images"), std::string::npos) << text;
  EXPECT_NE(text.find("DTT refined"), std::string::npos) << text;
  const Model m = loadModel(dir + "/pin.dtt");
  ASSERT_GE(m.templates.size(), 2u);
  for (const Template& t : m.templates) {
    EXPECT_LE(t.levels[0].features.size(), 40u);
    EXPECT_GE(t.levels[0].features.size(), 8u);
  }
  EXPECT_EQ(std::system((common + " --method cascade 2>/dev/null").c_str()) >> 8, 2);
  EXPECT_EQ(std::system((common + " --negatives " + dir + " 2>/dev/null").c_str()) >> 8, 2) << "line2d takes no negatives";
  EXPECT_EQ(std::system((common + " --method dtt --negatives " + dir + "/absent --cache " + dir + "/cache 2>/dev/null").c_str()) >> 8, 1)
      << "a missing negatives folder fails";
  fs::remove_all(dir);
}

// dtt-train --method dtt-opt learns templates and their cascades; --upgrade adds cascades to a
// LINE-2D model in place; the models load, and matching them through the cascades finds the pin
// where exhaustive matching does.
TEST(DttTrainTool, DttOptAndUpgradeWriteCascades) {
  const std::string tool = std::string(DTT_BUILD_ROOT) + "/tools/dtt-train/dtt-train";
  const std::string dir = (fs::temp_directory_path() / ("dtt-tool-opt-" + std::to_string(getpid()))).string();
  fs::create_directories(dir + "/neg");
  for (unsigned i = 0; i < 3; ++i) {
    cv::Mat big;
    cv::resize(stripedClutter(400 + i), big, {640, 480});
    cv::imwrite(dir + "/neg/c" + std::to_string(i) + ".png", big);
  }
  const std::string image = std::string(DTT_SOURCE_ROOT) + "/examples/data/pin/train.png";
  const std::string common = tool + " --image " + image + " --auto-mask --name pin --rotations -60:60:15 --overwrite";
  const std::string opt = common + " --method dtt-opt --clusters 2 --negatives " + dir + "/neg --cache " + dir +
                          "/cache --output " + dir + "/opt.dtt 2> " + dir + "/log";
  ASSERT_EQ(std::system(opt.c_str()), 0) << opt;
  std::ifstream log(dir + "/log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("cascades pin"), std::string::npos) << text;
  EXPECT_NE(text.find("in 2 clusters"), std::string::npos) << text;
  const Model m = loadModel(dir + "/opt.dtt");
  EXPECT_EQ(m.cascades.size(), 2u);
  EXPECT_EQ(validateCascades(m), "");
  EXPECT_EQ(m.calibration.size(), m.templates.size()) << "dtt-opt calibrates the scores";
  // dtt-inspect reports them.
  const std::string inspect = std::string(DTT_BUILD_ROOT) + "/tools/dtt-inspect/dtt-inspect --json " + dir +
                              "/opt.dtt > " + dir + "/inspect.json";
  ASSERT_EQ(std::system(inspect.c_str()), 0);
  std::ifstream ij(dir + "/inspect.json");
  const std::string itext((std::istreambuf_iterator<char>(ij)), std::istreambuf_iterator<char>());
  EXPECT_NE(itext.find("\"cascades\":2"), std::string::npos) << itext;
  EXPECT_NE(itext.find("\"calibrated\":true"), std::string::npos) << itext;

  ASSERT_EQ(std::system((common + " --output " + dir + "/plain.dtt 2>/dev/null").c_str()), 0);
  const std::string up = tool + " --upgrade " + dir + "/plain.dtt --clusters 3 --negatives " + dir + "/neg --cache " +
                         dir + "/cache 2>/dev/null";
  ASSERT_EQ(std::system(up.c_str()), 0) << up;
  const Model u = loadModel(dir + "/plain.dtt");
  EXPECT_EQ(u.cascades.size(), 3u);
  const Model plain_again = [&] {
    Model x = u;
    x.cascades.clear();
    return x;
  }();
  const cv::Mat scene = cv::imread(image, cv::IMREAD_COLOR);
  MatchOptions ex;
  ex.method = MatchMethod::Exhaustive;
  const auto e = Matcher(std::make_shared<Model>(plain_again)).detect(scene, ex);
  const auto c = Matcher(std::make_shared<Model>(u)).detect(scene, MatchOptions());
  ASSERT_FALSE(e.empty());
  ASSERT_FALSE(c.empty()) << "the cascades let the training image through";
  EXPECT_EQ(c[0].template_id, e[0].template_id);
  EXPECT_EQ(c[0].score, e[0].score);
  // Bad uses are usage errors; a missing model fails and names it.
  EXPECT_EQ(std::system((tool + " --upgrade " + dir + "/plain.dtt --method dtt 2>/dev/null").c_str()) >> 8, 2);
  EXPECT_EQ(std::system((common + " --clusters 3 --output " + dir + "/x.dtt 2>/dev/null").c_str()) >> 8, 2)
      << "--clusters needs dtt-opt";
  const std::string missing = tool + " --upgrade " + dir + "/absent.dtt 2> " + dir + "/err";
  EXPECT_EQ(std::system(missing.c_str()) >> 8, 1);
  std::ifstream err(dir + "/err");
  const std::string etext((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(etext.find("absent.dtt"), std::string::npos) << etext;
  fs::remove_all(dir);
}
