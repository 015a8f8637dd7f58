// The real LM-O ground truth ($DTT_DATA/lmo/test/000002) read back through synthetic detections made
// from the GT itself: every object present must score AP 1. Fails (never skips) without the data.
#include "dtt/eval.hpp"
#include "eval_test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using namespace dtt::eval;

namespace {

const std::string kScene = "lmo/test/000002";

nlohmann::json readJson(const fs::path& p) {
  std::ifstream f(p);
  if (!f) throw std::runtime_error("cannot read " + p.string());
  return nlohmann::json::parse(f);
}

// One dtt-detect line per rgb/ frame, its boxes the GT bbox_visib (or, with by_frame, dttjson lines).
std::string syntheticDetections(const fs::path& scene, bool by_frame, std::set<std::string>* objects) {
  const auto gt = readJson(scene / "scene_gt.json"), info = readJson(scene / "scene_gt_info.json");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(scene / "rgb")) files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  std::ostringstream out;
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string id = std::to_string(std::stoi(fs::path(files[i]).stem().string()));
    nlohmann::json line;
    if (by_frame) line["frame"] = i; else line["image"] = "rgb/" + files[i];
    nlohmann::json list = nlohmann::json::array();
    for (size_t k = 0; k < gt.at(id).size(); ++k) {
      const int obj = gt[id][k]["obj_id"].get<int>();
      const std::string name = lmoNames().at(obj);
      objects->insert(name);
      list.push_back({{"object", name}, {"score", 100.0 - k}, {"box", info[id][k]["bbox_visib"]},
                      {"pose", {{"R", gt[id][k]["cam_R_m2c"]}, {"t", gt[id][k]["cam_t_m2c"]}}}});
    }
    line[by_frame ? "objects" : "detections"] = list;
    out << line.dump() << "\n";
  }
  return out.str();
}

}  // namespace

TEST(EvalLmo, GtAsDetectionsScoresApOne) {
  const fs::path scene = fs::path(test::dataDir()) / kScene;
  ASSERT_TRUE(fs::exists(scene / "scene_gt.json")) << "LM-O data missing: looked in " << scene;
  const auto gt = loadGroundTruth(scene.string());
  EXPECT_GE(gt.images.size(), 200u);  // GT covers all 200 frames
  for (bool by_frame : {false, true}) {
    std::set<std::string> objects;
    std::istringstream in(syntheticDetections(scene, by_frame, &objects));
    const auto dets = parseDetections(in, "synthetic.jsonl");
    EvalOptions o;
    o.difficult_below = 0.5;
    const auto r = evaluate(gt, dets, o);
    EXPECT_EQ(r.images, static_cast<int>(dets.frames.size()));
    EXPECT_EQ(r.images, 100);  // only the frames on disk
    EXPECT_TRUE(r.symmetry_aware);  // models_info.json found beside the scene
    ASSERT_EQ(r.objects.size(), objects.size());
    EXPECT_EQ(objects.size(), 8u);
    for (const auto& m : r.objects) {
      EXPECT_TRUE(objects.count(m.name)) << m.name;
      EXPECT_GT(m.gt, 0) << m.name;
      EXPECT_DOUBLE_EQ(m.ap50, 1.0) << m.name;
      EXPECT_DOUBLE_EQ(m.ap70, 1.0) << m.name;
      EXPECT_DOUBLE_EQ(m.fppi, 0.0) << m.name;
      EXPECT_EQ(m.pose_pairs, m.gt) << m.name;
      EXPECT_NEAR(m.rot_err_median_deg, 0.0, 1e-3) << m.name;
      EXPECT_NEAR(m.trans_err_median_mm, 0.0, 1e-6) << m.name;
    }
    EXPECT_EQ(r.mean.gt + r.mean.difficult, r.mean.detections);
  }
}

// BOP's pose metrics (issue 11): GT poses as detections score MSPD and ADD(-S) recall 1; poses
// pushed sideways by a fifth of the diameter fail ADD (0.1 diameter) and part of MSPD's
// thresholds. The points come through GtOptions::read_points (dtt-eval passes Assimp's reader);
// here a sphere of the object's size stands in for each mesh.
TEST(EvalLmo, MspdAndAddRecall) {
  const fs::path scene = fs::path(test::dataDir()) / kScene;
  ASSERT_TRUE(fs::exists(scene / "scene_gt.json")) << "LM-O data missing: looked in " << scene;
  GtOptions go;
  std::vector<std::string> asked;
  go.read_points = [&](const std::string& ply) {
    asked.push_back(ply);
    std::vector<cv::Vec3f> pts;
    for (int i = 0; i < 500; ++i) {  // a Fibonacci sphere of radius 50 mm
      const double z = 1 - 2 * (i + 0.5) / 500, r = std::sqrt(1 - z * z), a = i * 2.399963;
      pts.emplace_back(static_cast<float>(50 * r * std::cos(a)), static_cast<float>(50 * r * std::sin(a)),
                       static_cast<float>(50 * z));
    }
    return pts;
  };
  const auto gt = loadGroundTruth(scene.string(), go);
  EXPECT_EQ(asked.size(), 8u) << "one mesh per LM-O object";
  EXPECT_EQ(gt.points.size(), 8u);
  EXPECT_EQ(gt.diameters.size(), 8u);
  EXPECT_GE(gt.cameras.size(), 100u);
  std::set<std::string> objects;
  std::istringstream in(syntheticDetections(scene, false, &objects));
  auto dets = parseDetections(in, "synthetic.jsonl");
  EvalOptions o;
  o.difficult_below = 0.5;
  const auto exact = evaluate(gt, dets, o);
  for (const auto& m : exact.objects) {
    EXPECT_DOUBLE_EQ(m.mspd_recall, 1.0) << m.name;
    EXPECT_DOUBLE_EQ(m.add_recall, 1.0) << m.name;
    EXPECT_NEAR(m.mspd_median_px, 0.0, 1e-6) << m.name;
  }
  EXPECT_DOUBLE_EQ(exact.mean.mspd_recall, 1.0);
  for (auto& f : dets.frames)
    for (auto& d : f.detections) {
      int id = 0;
      for (const auto& [obj, names] : gt.aliases)
        if (std::find(names.begin(), names.end(), d.object) != names.end()) id = obj;
      d.pose.t[0] += 0.2 * gt.diameters.at(id);
    }
  const auto moved = evaluate(gt, dets, o);
  for (const auto& m : moved.objects) {
    EXPECT_DOUBLE_EQ(m.add_recall, 0.0) << m.name;
    EXPECT_GT(m.mspd_recall, 0.0) << m.name;
    EXPECT_LT(m.mspd_recall, 1.0) << m.name;
    EXPECT_GT(m.mspd_median_px, 5.0) << m.name;
  }
}
