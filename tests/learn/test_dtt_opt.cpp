// DTT-OPT: clustering, boosting, Multiple Instance Pruning, the cascade chunk of the model file,
// and the matcher's cascade stage against exhaustive matching.
#include "../core/model_bytes.hpp"
#include "../core/synthetic.hpp"
#include "dtt/learn/calibration.hpp"
#include "dtt/learn/dtt_opt.hpp"
#include "dtt/learn/feature_svm.hpp"
#include "dtt/learn/feature_tuning.hpp"
#include "dtt/learn/mip.hpp"
#include "dtt/matcher.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace dtt;

namespace {

std::string scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("dtt-opt-" + std::to_string(getpid()));
  fs::create_directories(d);
  return (d / name).string();
}

// Negatives: plain synthetic clutter (it holds no arrow).
learn::NegativePool clutterPool(const Params& p) {
  const std::string dir = scratch("negatives");
  fs::create_directories(dir);
  for (unsigned i = 0; i < 4; ++i) cv::imwrite(dir + "/clutter" + std::to_string(i) + ".png", test::clutter({320, 240}, 300 + i));
  learn::NegativeOptions o;
  o.windows = 3000;
  learn::NegativePool pool = learn::buildNegativePool({dir}, p, o);
  fs::remove_all(dir);
  return pool;
}

// The arrow model's views as positives: the training view rotated and scaled like each template.
std::vector<learn::PositiveView> arrowViews(const Model& m, float size) {
  const test::TrainView v = test::arrowTrainView(size);
  std::vector<learn::PositiveView> out;
  for (const Template& t : m.templates) {
    cv::Mat img(v.image.size(), v.image.type(), cv::Scalar::all(128));
    const cv::Point2f c(img.cols / 2.0f, img.rows / 2.0f);
    test::drawArrow(img, c, t.rotation, t.scale, size);
    const cv::Point origin0(static_cast<int>(std::lround(c.x - t.anchor.x)), static_cast<int>(std::lround(c.y - t.anchor.y)));
    out.push_back(learn::positiveFromImage(t, img, origin0, m.params));
  }
  return out;
}

struct Fixture {
  Params params;
  Model model;
  learn::NegativePool pool;
  Fixture() {
    params.T = {4, 8};
    model = test::arrowModel(80, {-180, 170, 10}, {0.9f, 1.1f, 0.1f}, params);
    pool = clutterPool(params);
  }
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

Model withCascades(learn::CascadeStats* st = nullptr, int clusters = 4) {
  const Fixture& f = fixture();
  Model m = f.model;
  learn::DttOptOptions o;
  o.cluster.clusters = clusters;
  learn::setCascades(m, 0, learn::buildCascades(m, 0, arrowViews(m, 80), f.pool, o, st));
  return m;
}

TEST(Mip, EveryBagTheFullClassifierAcceptsSurvives) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const size_t stages = 1 + rng() % 12, windows = 200;
    std::vector<std::vector<uint8_t>> fires(stages, std::vector<uint8_t>(windows));
    std::vector<float> alpha(stages);
    for (size_t t = 0; t < stages; ++t) {
      alpha[t] = 0.1f + static_cast<float>(rng() % 100) / 25.0f;
      for (auto& f : fires[t]) f = rng() % 3 != 0;
    }
    std::vector<std::vector<int>> bags;
    for (int b = 0; b < 20; ++b) {
      std::vector<int> bag;
      for (int k = 0; k < 9; ++k) bag.push_back(static_cast<int>(rng() % windows));
      bags.push_back(bag);
    }
    auto total = [&](int w) {
      float s = 0;
      for (size_t t = 0; t < stages; ++t) s += fires[t][w] ? alpha[t] : 0.0f;
      return s;
    };
    // With the default final threshold every bag survives; with a given one, every bag with a
    // window the full classifier accepts.
    for (float theta : {std::numeric_limits<float>::quiet_NaN(), 0.6f * std::accumulate(alpha.begin(), alpha.end(), 0.0f)}) {
      const std::vector<float> reject = learn::mipThresholds(fires, alpha, bags, theta);
      ASSERT_EQ(reject.size(), stages);
      for (size_t t = 1; t < stages; ++t) EXPECT_GE(reject[t], reject[t - 1]);
      for (const auto& bag : bags) {
        bool accepted = std::isnan(theta), survives = false;
        for (int w : bag) {
          accepted = accepted || total(w) >= theta;
          survives = survives || learn::passesCascade(fires, alpha, reject, static_cast<size_t>(w));
        }
        if (accepted) {
          EXPECT_TRUE(survives) << "trial " << trial;
        }
      }
    }
  }
}

TEST(Boost, PicksTheTemplateThatSeparatesAndItsThreshold) {
  learn::ScoreTable t;
  t.features = {10, 10, 10};
  std::mt19937 rng(3);
  t.raw.assign(3, {});
  for (int i = 0; i < 400; ++i) {
    const bool pos = i < 100;
    t.positive.push_back(pos);
    t.raw[0].push_back(static_cast<uint16_t>(rng() % 41));                     // noise
    t.raw[1].push_back(static_cast<uint16_t>(pos ? 30 + rng() % 11 : rng() % 28));  // separates at 30
    t.raw[2].push_back(static_cast<uint16_t>(pos ? 20 + rng() % 21 : rng() % 31));  // overlaps
  }
  const auto weak = learn::adaBoost(t);
  ASSERT_FALSE(weak.empty());
  EXPECT_EQ(weak[0].candidate, 1);
  EXPECT_GE(weak[0].raw_tau, 28);
  EXPECT_LE(weak[0].raw_tau, 30);
  EXPECT_LT(weak[0].error, 1e-6);
  EXPECT_EQ(weak.size(), 1u) << "a perfect weak classifier ends the boosting";
}

TEST(Cluster, GroupsSimilarViewsApart) {
  const Fixture& f = fixture();
  std::vector<int> ids;
  for (const Template& t : f.model.templates) ids.push_back(t.id);
  learn::ClusterOptions o;
  o.clusters = 4;
  const auto clusters = learn::clusterTemplates(f.model, ids, o);
  ASSERT_EQ(clusters.size(), 4u);
  // Gradient orientations are modulo 180 degrees, and so, nearly, is the arrow's outline.
  auto apart = [](float a, float b) {
    const float d = test::angleDistance(a, b);
    return std::min(d, 180.0f - d);
  };
  size_t total = 0;
  double spread = 0;  // mean angle between a member and its cluster's other members
  for (const auto& c : clusters) {
    total += c.size();
    for (int a : c)
      for (int b : c) spread += apart(f.model.templates[a].rotation, f.model.templates[b].rotation);
  }
  EXPECT_EQ(total, ids.size());
  double all = 0;
  for (int a : ids)
    for (int b : ids) all += apart(f.model.templates[a].rotation, f.model.templates[b].rotation);
  size_t pairs = 0;
  for (const auto& c : clusters) pairs += c.size() * c.size();
  EXPECT_LT(spread / pairs, 0.6 * all / (ids.size() * ids.size())) << "clusters hold nearby rotations";
}

TEST(Cascades, KeepTrainingPositivesAndRejectMostClutter) {
  learn::CascadeStats st;
  const Model m = withCascades(&st);
  ASSERT_EQ(m.cascades.size(), 4u);
  EXPECT_EQ(st.positive_bags_lost, 0);
  EXPECT_GT(st.positives, 0);
  EXPECT_LT(st.negatives_passed, 0.5) << "the cascades reject most pool windows";
  EXPECT_EQ(validateCascades(m), "");
  for (const Cascade& c : m.cascades) EXPECT_FALSE(c.stages.empty());
}

// A cascade that rejects nothing finds exactly what exhaustive matching finds; a trained one finds
// only what exhaustive matching finds (same template, place and score), and the arrow still.
TEST(Cascades, MatchLikeExhaustiveMatchingWhereWindowsPass) {
  const Model trained = withCascades();
  Model open = trained;
  for (Cascade& c : open.cascades)
    for (CascadeStage& s : c.stages) s.reject = -1e9f;
  cv::Mat scene = test::clutter({400, 320}, 77);
  test::drawArrow(scene, {200, 160}, 30, 1.0f, 80);
  test::drawArrow(scene, {90, 80}, -120, 0.9f, 80);
  MatchOptions exhaustive;
  exhaustive.threshold = 70;
  exhaustive.method = MatchMethod::Exhaustive;
  MatchOptions cascade = exhaustive;
  cascade.method = MatchMethod::Auto;
  const auto pyr = buildPyramid(scene, trained.params);
  const auto ex = Matcher(std::make_shared<Model>(trained)).match(*pyr, exhaustive);
  MatchTimings mt;
  const auto all_pass = Matcher(std::make_shared<Model>(open)).match(*pyr, cascade, &mt);
  ASSERT_FALSE(ex.empty());
  ASSERT_EQ(all_pass.size(), ex.size());
  for (size_t i = 0; i < ex.size(); ++i) {
    EXPECT_EQ(all_pass[i].template_id, ex[i].template_id);
    EXPECT_EQ(all_pass[i].x, ex[i].x);
    EXPECT_EQ(all_pass[i].y, ex[i].y);
    EXPECT_EQ(all_pass[i].score, ex[i].score);
  }
  EXPECT_EQ(mt.windows, mt.windows_passed);
  mt = MatchTimings();
  const auto casc = Matcher(std::make_shared<Model>(trained)).match(*pyr, cascade, &mt);
  EXPECT_LT(mt.windows_passed, mt.windows / 2) << "most windows end in the cascades";
  ASSERT_FALSE(mt.stage_in.empty());
  ASSERT_FALSE(casc.empty());
  for (const Match& c : casc) {
    const TemplateLevel& l0 = trained.templates[c.template_id].levels[0];
    EXPECT_FLOAT_EQ(c.score, Matcher::scoreAt(l0, pyr->levels[0], c.x, c.y)) << "a cascade match scores as exhaustive";
    bool found = false;
    for (const Match& e : ex) found = found || (e.template_id == c.template_id && std::abs(e.x - c.x) <= 4 &&
                                                std::abs(e.y - c.y) <= 4 && e.score >= c.score);
    EXPECT_TRUE(found) << "template " << c.template_id << " at " << c.x << "," << c.y;
  }
  for (const cv::Point2f centre : {cv::Point2f(200, 160), cv::Point2f(90, 80)}) {
    bool hit = false;
    for (const Match& c : casc) {
      const cv::Point2f mc(c.box.x + c.box.width / 2.0f, c.box.y + c.box.height / 2.0f);
      hit = hit || cv::norm(mc - centre) < 10;
    }
    EXPECT_TRUE(hit) << "the arrow at " << centre.x << "," << centre.y;
  }
}

// With cascade_best, only the best members of each passing window go on: every match is one of
// the cascades' own (same template, within the pixel search's reach, scoring no more), scored as
// exhaustive matching scores it, fewer of them, and the arrows are still found.
TEST(Cascades, BestMembersPerWindowKeepTheObjectsWithFewerMatches) {
  const auto model = std::make_shared<Model>(withCascades());
  cv::Mat scene = test::clutter({400, 320}, 77);
  test::drawArrow(scene, {200, 160}, 30, 1.0f, 80);
  test::drawArrow(scene, {90, 80}, -120, 0.9f, 80);
  const auto pyr = buildPyramid(scene, model->params);
  const Matcher matcher(model);
  MatchOptions all;
  all.threshold = 70;
  const auto every = matcher.match(*pyr, all);
  ASSERT_FALSE(every.empty());
  size_t previous = 0;
  for (int best : {1, 2, 4}) {
    MatchOptions o = all;
    o.cascade_best = best;
    const auto kept = matcher.match(*pyr, o);
    if (best == 1) {
      EXPECT_LT(kept.size(), every.size()) << "one member a window prunes matches";
    }
    EXPECT_LE(kept.size(), every.size()) << "cascade_best " << best;
    EXPECT_GE(kept.size(), previous) << "more members a window keep more matches";
    previous = kept.size();
    for (const Match& c : kept) {
      EXPECT_FLOAT_EQ(c.score, Matcher::scoreAt(model->templates[c.template_id].levels[0], pyr->levels[0], c.x, c.y));
      bool found = false;
      for (const Match& e : every)
        found = found || (e.template_id == c.template_id && std::abs(e.x - c.x) <= 4 && std::abs(e.y - c.y) <= 4 &&
                          e.score >= c.score);
      EXPECT_TRUE(found) << "cascade_best " << best << ": template " << c.template_id << " at " << c.x << "," << c.y;
    }
    for (const cv::Point2f centre : {cv::Point2f(200, 160), cv::Point2f(90, 80)}) {
      bool hit = false;
      for (const Match& c : kept) {
        const cv::Point2f mc(c.box.x + c.box.width / 2.0f, c.box.y + c.box.height / 2.0f);
        hit = hit || cv::norm(mc - centre) < 10;
      }
      EXPECT_TRUE(hit) << "cascade_best " << best << ": the arrow at " << centre.x << "," << centre.y;
    }
  }
  for (int bad : {-1, 65}) {
    MatchOptions o = all;
    o.cascade_best = bad;
    EXPECT_THROW(matcher.match(*pyr, o), std::invalid_argument) << bad;
  }
}

// Cascades read other members at each window: a pyramid of the regions' search area only
// still gives the whole frame's cascade matches in the regions.
TEST(Cascades, ASearchAreaPyramidGivesTheWholeFramesMatchesInTheRegions) {
  const auto model = std::make_shared<Model>(withCascades());
  const Matcher matcher(model);
  cv::Mat scene = test::clutter({480, 360}, 78);
  test::drawArrow(scene, {200, 160}, 30, 1.0f, 80);
  test::drawArrow(scene, {90, 80}, -120, 0.9f, 80);
  test::drawArrow(scene, {380, 270}, 75, 1.1f, 80);
  const auto whole = buildPyramid(scene, model->params);
  PyramidBuilder builder(model->params);
  MatchOptions o;
  o.threshold = 65;
  cv::RNG rng(5);
  int compared = 0, parts = 0;
  for (int trial = 0; trial < 30; ++trial) {
    o.regions = {cv::Rect2d(rng.uniform(-20.0, 440.0), rng.uniform(-20.0, 320.0), rng.uniform(20, 160),
                            rng.uniform(20, 160))};
    const auto want = matcher.match(*whole, o);
    const cv::Rect area = searchArea(*model, scene.size(), o.regions);
    parts += area.area() < scene.size().area();
    const auto got = matcher.match(*builder.build(scene, nullptr, cv::Mat(), area), o);
    ASSERT_EQ(got.size(), want.size()) << "trial " << trial << ", area " << area;
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].template_id, want[i].template_id);
      EXPECT_EQ(got[i].x, want[i].x);
      EXPECT_EQ(got[i].y, want[i].y);
      EXPECT_EQ(got[i].score, want[i].score);
    }
    compared += static_cast<int>(want.size());
  }
  EXPECT_GT(compared, 30) << "the regions hold matches to compare";
  EXPECT_GT(parts, 10) << "the cascades' reach leaves most regions a part of the frame";
}

using dtt::test::chunkAt;
using dtt::test::fixCrc;
using dtt::test::kHeader;
using dtt::test::readFile;
using dtt::test::writeFile;
size_t cascadeChunk(const std::vector<char>& d) { return chunkAt(d, "CASC"); }

TEST(CascadeChunk, RoundTripsAndOlderReadersSkipIt) {
  const Model m = withCascades();
  const std::string p = scratch("opt.dttm");
  saveModel(m, p);
  const Model back = loadModel(p);
  ASSERT_EQ(back.cascades.size(), m.cascades.size());
  for (size_t i = 0; i < m.cascades.size(); ++i) {
    EXPECT_EQ(back.cascades[i].object_id, m.cascades[i].object_id);
    EXPECT_EQ(back.cascades[i].members, m.cascades[i].members);
    ASSERT_EQ(back.cascades[i].stages.size(), m.cascades[i].stages.size());
    for (size_t s = 0; s < m.cascades[i].stages.size(); ++s) {
      EXPECT_EQ(back.cascades[i].stages[s].template_id, m.cascades[i].stages[s].template_id);
      EXPECT_EQ(back.cascades[i].stages[s].tau, m.cascades[i].stages[s].tau);
      EXPECT_EQ(back.cascades[i].stages[s].alpha, m.cascades[i].stages[s].alpha);
      EXPECT_EQ(back.cascades[i].stages[s].reject, m.cascades[i].stages[s].reject);
    }
  }
  // A reader that predates the chunk sees an unknown tag: renamed here, it is skipped.
  auto d = readFile(p);
  const size_t at = cascadeChunk(d);
  ASSERT_GT(at, 0u);
  std::memcpy(d.data() + at, "ZZZZ", 4);
  fixCrc(d);
  writeFile(p, d);
  const Model old = loadModel(p);
  EXPECT_TRUE(old.cascades.empty());
  EXPECT_EQ(old.templates.size(), m.templates.size());
  fs::remove_all(fs::path(p).parent_path());
}

void expectRefused(const std::vector<char>& d, const std::string& needle) {
  const std::string p = scratch("bad.dttm");
  writeFile(p, d);
  try {
    loadModel(p);
    ADD_FAILURE() << "loaded a model with " << needle;
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << "names the file: " << e.what();
  }
}

TEST(CascadeChunk, CorruptOrMismatchedCascadesAreRefused) {
  Model m = withCascades();
  const std::string p = scratch("good.dttm");
  saveModel(m, p);
  const auto good = readFile(p);
  const size_t at = cascadeChunk(good);
  ASSERT_GT(at, 0u);
  const size_t body = at + 16;
  // The first cascade's object id (body + 4) names a missing object.
  auto d = good;
  const int32_t bad_object = 7;
  std::memcpy(d.data() + body + 4, &bad_object, 4);
  fixCrc(d);
  expectRefused(d, "cascade 0: object 7 does not exist");
  // Its first member (after the member count) names a missing template.
  d = good;
  const int32_t bad_member = 99999;
  std::memcpy(d.data() + body + 12, &bad_member, 4);
  fixCrc(d);
  expectRefused(d, "template 99999 does not exist");
  // A huge member count is refused, not allocated.
  d = good;
  const uint32_t huge = 0x7fffffff;
  std::memcpy(d.data() + body + 8, &huge, 4);
  fixCrc(d);
  expectRefused(d, "member count");
  // A truncated chunk (its size cut, the rest dropped).
  d = good;
  uint64_t size = 0;
  std::memcpy(&size, d.data() + at + 8, 8);
  const size_t end = body + size;
  d.erase(d.begin() + static_cast<long>(end - 6), d.begin() + static_cast<long>(end));
  size -= 6;
  std::memcpy(d.data() + at + 8, &size, 8);
  const uint64_t payload = d.size() - kHeader;
  std::memcpy(d.data() + 16, &payload, 8);
  fixCrc(d);
  expectRefused(d, "cascades");
  // A model built in memory with a broken cascade is refused by the matcher.
  Model broken = m;
  broken.cascades[0].stages[0].template_id = -3;
  EXPECT_THROW(Matcher(std::make_shared<Model>(broken)), std::invalid_argument);
  broken = m;
  broken.cascades[0].stages[0].alpha = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(validateCascades(broken), "");
  fs::remove_all(fs::path(p).parent_path());
}

// Calibration: after it, every template's clutter quantile sits at the reference; a full score
// stays 100; matching applies the threshold to the calibrated scores and reports them.
TEST(Calibration, EqualisesTheClutterQuantileAcrossTemplates) {
  const Fixture& f = fixture();
  Model m = f.model;
  const learn::CalibrationStats st = learn::calibrateScores(m, f.pool);
  ASSERT_EQ(m.calibration.size(), m.templates.size());
  EXPECT_EQ(st.templates, static_cast<int>(m.templates.size()));
  EXPECT_LT(st.quantile_min, st.quantile_max) << "the templates differ in how clutter scores them";
  EXPECT_EQ(validateCalibration(m), "");
  for (size_t i = 0; i < m.templates.size(); ++i) {
    const TemplateLevel& l = m.templates[i].levels[0];
    std::vector<double> cal;
    std::vector<uint8_t> r(l.features.size());
    const learn::CalibrationOptions co;
    const size_t want = static_cast<size_t>(co.windows);
    const size_t stride = std::max<size_t>(1, f.pool.windows.size() / want);
    for (size_t k = 0; k < f.pool.windows.size() && cal.size() < want; k += stride) {
      if (!learn::fits(f.pool, k, 0, l.width, l.height)) continue;
      learn::andWindow(f.pool, k, 0, l, r.data());
      int sum = 0;
      for (uint8_t v : r) sum += v;
      cal.push_back(m.calibration[i].apply(100.0f * sum / (4.0f * l.features.size())));
    }
    std::sort(cal.begin(), cal.end());
    EXPECT_NEAR(cal[std::min(cal.size() - 1, static_cast<size_t>(co.quantile * cal.size()))], st.reference, 0.5)
        << "template " << i;
    EXPECT_FLOAT_EQ(m.calibration[i].apply(100), 100);
  }
  cv::Mat scene = test::clutter({400, 320}, 91);
  test::drawArrow(scene, {200, 160}, 30, 1.0f, 80);
  const auto pyr = buildPyramid(scene, m.params);
  MatchOptions o;
  o.threshold = 75;
  const auto cal = Matcher(std::make_shared<Model>(m)).match(*pyr, o);
  ASSERT_FALSE(cal.empty());
  for (const Match& c : cal) {
    EXPECT_GE(c.score, 75.0f);
    const float plain = Matcher::scoreAt(m.templates[c.template_id].levels[0], pyr->levels[0], c.x, c.y);
    EXPECT_NEAR(c.score, m.calibration[c.template_id].apply(plain), 1e-3);
  }
  o.calibrated = false;
  Model identity = m;
  identity.calibration.assign(m.templates.size(), ScoreCalibration());
  MatchOptions on = o;
  on.calibrated = true;
  const auto a = Matcher(std::make_shared<Model>(m)).match(*pyr, o);
  const auto b = Matcher(std::make_shared<Model>(identity)).match(*pyr, on);
  ASSERT_EQ(a.size(), b.size()) << "calibration off equals an identity calibration";
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].score, b[i].score);
}

TEST(CalibrationChunk, RoundTripsAndAMismatchIsRefused) {
  const Fixture& f = fixture();
  Model m = f.model;
  learn::calibrateScores(m, f.pool);
  const std::string p = scratch("cal.dttm");
  saveModel(m, p);
  const Model back = loadModel(p);
  ASSERT_EQ(back.calibration.size(), m.calibration.size());
  for (size_t i = 0; i < m.calibration.size(); ++i) {
    EXPECT_EQ(back.calibration[i].a, m.calibration[i].a);
    EXPECT_EQ(back.calibration[i].b, m.calibration[i].b);
  }
  Model bad = m;
  bad.calibration.pop_back();
  EXPECT_NE(validateCalibration(bad), "");
  EXPECT_THROW(Matcher(std::make_shared<Model>(bad)), std::invalid_argument);
  try {
    saveModel(bad, p);
    ADD_FAILURE() << "saved a calibration that does not fit";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("not saved"), std::string::npos) << e.what();
  }
  EXPECT_EQ(loadModel(p).calibration.size(), m.calibration.size()) << "the file on disk is untouched";
  // A negative scale written into the file is refused on loading, by template.
  auto d = readFile(p);
  const size_t at = chunkAt(d, "TCAL");
  ASSERT_GT(at, 0u);
  const float neg = -1;
  std::memcpy(d.data() + at + 16 + 4, &neg, 4);
  fixCrc(d);
  writeFile(p, d);
  try {
    loadModel(p);
    ADD_FAILURE() << "loaded a negative calibration scale";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("calibration of template 0"), std::string::npos) << e.what();
  }
  // Templates added to a calibrated model get the identity until recalibrated.
  Model grown = m;
  grown.addTemplate(m.templates[0]);
  EXPECT_EQ(validateCalibration(grown), "");
  EXPECT_EQ(grown.calibration.back().a, 1.0f);
  fs::remove_all(fs::path(p).parent_path());
}

// Feature tuning: every tuned template keeps its error target on the pool, within R - r .. R + r
// features, and the discriminative ones get fewer.
TEST(FeatureTuning, TunedTemplatesKeepTheirErrorTarget) {
  Params params;
  params.T = {4, 8};
  const Model m = test::arrowModel(80, {-180, 170, 30}, {1, 1, 1}, params, 126);
  const learn::NegativePool& pool = fixture().pool;
  learn::TuningOptions o;
  o.r = 16;
  o.error_score = 50;  // the synthetic clutter is milder than real clutter: errors at 65 % are rare
  const int R = 40;
  int shrunk = 0;
  for (const Template& t : m.templates) {
    const TemplateLevel& lev = t.levels[0];
    learn::FeatureSvmOptions so;
    so.keep = R + o.r;
    const learn::FeatureSvmResult svm = learn::selectByFeatureSvm(lev, {}, pool, so);
    ASSERT_GE(svm.kept.size(), static_cast<size_t>(R));
    TemplateLevel tuned = lev;
    const learn::TuningResult r = learn::tuneFeatureCount(tuned, svm.kept, R, pool, 0, o);
    EXPECT_GE(r.after, R - o.r);
    EXPECT_LE(r.after, static_cast<int>(svm.kept.size()));
    EXPECT_EQ(tuned.features.size(), static_cast<size_t>(r.after));
    EXPECT_LE(r.error, r.target + 1e-12);
    EXPECT_NEAR(learn::poolError(tuned, pool, 0, o), r.error, 1e-12) << "the kept features err as reported";
    shrunk += r.after < R;
  }
  EXPECT_GT(shrunk, 0) << "some templates need fewer than R features for the same error";
  // A ranked index past the level's features is refused.
  TemplateLevel lev = m.templates[0].levels[0];
  EXPECT_THROW(learn::tuneFeatureCount(lev, {0, 1, 9999}, 2, pool, 0, o), std::invalid_argument);
}

}  // namespace
