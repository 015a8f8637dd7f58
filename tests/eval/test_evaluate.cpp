// Matching and per-object metrics on small hand-made cases with known answers.
#include "dtt/eval.hpp"
#include "eval_test_util.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include <cmath>
#include <sstream>

using namespace dtt::eval;
using dtt::eval::test::TempDir;

namespace {

// Two images; "part" in both, "pin" in the second one.
const char* kBoxes = R"({"images": [
  {"image": "a.png", "objects": [{"object": "part", "box": [10, 10, 100, 100]}]},
  {"image": "b.png", "objects": [{"object": "part", "box": [200, 50, 80, 60]},
                                 {"object": "pin", "box": [0, 0, 40, 20]}]}
]})";

GroundTruth boxesGt(const TempDir& dir, const char* text = kBoxes) {
  return loadGroundTruth(dir.write("gt.json", text));
}

DetectionsFile dets(const std::string& text) {
  std::istringstream in(text);
  return parseDetections(in, "dets.jsonl");
}

std::string det(const std::string& obj, double score, double x, double y, double w, double h) {
  std::ostringstream s;
  s << R"({"object": ")" << obj << R"(", "score": )" << score << R"(, "box": [)" << x << ", " << y << ", " << w
    << ", " << h << "]}";
  return s.str();
}

const ObjectMetrics& object(const EvalResult& r, const std::string& name) {
  for (const auto& m : r.objects)
    if (m.name == name) return m;
  throw std::runtime_error("no object " + name);
}

}  // namespace

TEST(EvalEvaluate, PerfectDetectionsGiveApOne) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" + det("part", 90, 10, 10, 100, 100) +
                                             "]}\n" + R"({"image": "b.png", "detections": [)" +
                                             det("part", 80, 200, 50, 80, 60) + ", " + det("pin", 70, 0, 0, 40, 20) +
                                             "]}\n"));
  EXPECT_EQ(r.images, 2);
  ASSERT_EQ(r.objects.size(), 2u);
  for (const auto& m : r.objects) {
    EXPECT_DOUBLE_EQ(m.ap50, 1.0) << m.name;
    EXPECT_DOUBLE_EQ(m.ap70, 1.0) << m.name;
    EXPECT_DOUBLE_EQ(m.auc, 1.0) << m.name;
    EXPECT_DOUBLE_EQ(m.best_f1, 1.0) << m.name;
    EXPECT_DOUBLE_EQ(m.fppi, 0.0) << m.name;
  }
  EXPECT_EQ(object(r, "part").gt, 2);
  EXPECT_DOUBLE_EQ(r.mean.ap50, 1.0);
  EXPECT_EQ(r.mean.gt, 3);
}

TEST(EvalEvaluate, NoDetectionsGiveApZero) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets("{\"image\": \"a.png\", \"detections\": []}\n"
                                             "{\"image\": \"b.png\", \"detections\": []}\n"));
  ASSERT_EQ(r.objects.size(), 2u);
  for (const auto& m : r.objects) {
    EXPECT_DOUBLE_EQ(m.ap50, 0.0);
    EXPECT_DOUBLE_EQ(m.auc, 0.0);
    EXPECT_DOUBLE_EQ(m.p_at_r50, 0.0);
    EXPECT_EQ(m.detections, 0);
  }
  EXPECT_DOUBLE_EQ(r.mean.ap50, 0.0);
}

TEST(EvalEvaluate, OnlyImagesInTheDetectionsAreScored) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("part", 90, 10, 10, 100, 100) + "]}\n"));
  EXPECT_EQ(r.images, 1);
  ASSERT_EQ(r.objects.size(), 1u);  // "pin" only appears in b.png
  EXPECT_EQ(r.objects[0].gt, 1);
  EXPECT_DOUBLE_EQ(r.objects[0].ap50, 1.0);
}

TEST(EvalEvaluate, ShiftedBoxPassesIou50ButNot70) {
  TempDir dir;
  // Shifted by 25 px of 100: IoU = 75*100 / (2*10000 - 7500) = 0.6.
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("part", 90, 35, 10, 100, 100) + "]}\n"));
  const auto& m = object(r, "part");
  EXPECT_DOUBLE_EQ(m.ap50, 1.0);
  EXPECT_DOUBLE_EQ(m.ap70, 0.0);
  EvalOptions strict;
  strict.iou = 0.7;
  const auto r7 = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                              det("part", 90, 35, 10, 100, 100) + "]}\n"),
                           strict);
  EXPECT_DOUBLE_EQ(object(r7, "part").auc, 0.0);
  EXPECT_DOUBLE_EQ(object(r7, "part").fppi, 0.0);  // best F1 is 0: no threshold, no FP counted
}

TEST(EvalEvaluate, DuplicateDetectionsAreFalsePositives) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("part", 90, 10, 10, 100, 100) + ", " +
                                             det("part", 80, 12, 10, 100, 100) + "]}\n"));
  const auto& m = object(r, "part");
  ASSERT_EQ(m.pr.size(), 2u);
  EXPECT_EQ(m.pr[1].tp, 1);
  EXPECT_EQ(m.pr[1].fp, 1);
  EXPECT_DOUBLE_EQ(m.ap50, 1.0);  // the duplicate comes after full recall
  EXPECT_DOUBLE_EQ(m.auc, 1.0);  // 1 * 1, then a vertical drop to 0.5 adds no area
  EXPECT_DOUBLE_EQ(m.pr[1].precision, 0.5);
  EXPECT_DOUBLE_EQ(m.best_f1, 1.0);
  EXPECT_DOUBLE_EQ(m.fppi, 0.0);
}

TEST(EvalEvaluate, HigherScoreWinsTheMatch) {
  TempDir dir;
  // The worse-placed box scores higher, so it takes the GT; the better one becomes the FP.
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("part", 60, 10, 10, 100, 100) + ", " +
                                             det("part", 95, 30, 10, 100, 100) + "]}\n"));
  const auto& m = object(r, "part");
  EXPECT_DOUBLE_EQ(m.pr[0].threshold, 95);
  EXPECT_EQ(m.pr[0].tp, 1);
  EXPECT_EQ(m.pr[1].fp, 1);
}

TEST(EvalEvaluate, WrongObjectNameIsAFalsePositive) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("pin", 90, 10, 10, 100, 100) + "]}\n"));
  EXPECT_DOUBLE_EQ(object(r, "part").ap50, 0.0);
  const auto& pin = object(r, "pin");
  EXPECT_EQ(pin.gt, 0);
  EXPECT_TRUE(std::isnan(pin.ap50));  // no GT in the scored images: undefined, left out of the mean
  EXPECT_DOUBLE_EQ(pin.fppi, 1.0);
  EXPECT_DOUBLE_EQ(r.mean.ap50, 0.0);
}

TEST(EvalEvaluate, DifficultInstancesAreNeitherMissNorFalsePositive) {
  TempDir dir;
  const char* gt = R"({"images": [{"image": "a.png", "objects": [
      {"object": "part", "box": [10, 10, 100, 100]},
      {"object": "part", "box": [300, 300, 50, 50], "difficult": true},
      {"object": "part", "box": [500, 10, 50, 50], "visib_fract": 0.2}]}]})";
  // Found: the regular one and the difficult one; the low-visibility one is missed.
  const std::string line = R"({"image": "a.png", "detections": [)" + det("part", 90, 10, 10, 100, 100) + ", " +
                           det("part", 80, 300, 300, 50, 50) + "]}\n";
  const auto counted = evaluate(boxesGt(dir, gt), dets(line));
  const auto& c = object(counted, "part");
  EXPECT_EQ(c.gt, 2);  // "difficult": true always; visib_fract 0.2 only with a threshold
  EXPECT_EQ(c.difficult, 1);
  EXPECT_DOUBLE_EQ(c.ap50, 0.5);  // the visib 0.2 instance is a miss
  ASSERT_EQ(c.pr.size(), 1u);  // the detection on the difficult instance is ignored, not a FP
  EXPECT_EQ(c.pr[0].fp, 0);

  EvalOptions opts;
  opts.difficult_below = 0.5;
  const auto r = evaluate(boxesGt(dir, gt), dets(line), opts);
  const auto& m = object(r, "part");
  EXPECT_EQ(m.gt, 1);
  EXPECT_EQ(m.difficult, 2);
  EXPECT_DOUBLE_EQ(m.ap50, 1.0);
  EXPECT_DOUBLE_EQ(m.p_at_r70, 1.0);
  EXPECT_EQ(m.pr.back().fp, 0);
  EXPECT_EQ(m.detections, 2);
}

TEST(EvalEvaluate, PoseErrorsOfTruePositives) {
  TempDir dir;
  cv::Matx33d R_gt, delta;
  cv::Rodrigues(cv::Vec3d(0.3, 0.1, -0.2), R_gt);
  cv::Rodrigues(cv::Vec3d(0, 0, 10.0 * CV_PI / 180.0), delta);
  const cv::Matx33d R_det = R_gt * delta;
  auto mat = [](const cv::Matx33d& R) {
    std::ostringstream s;
    s.precision(17);
    for (int i = 0; i < 9; ++i) s << (i ? ", " : "") << R.val[i];
    return s.str();
  };
  const std::string gt = R"({"images": [{"image": "a.png", "objects": [{"object": "part", "box": [10, 10, 100, 100],
      "pose": {"R": [)" + mat(R_gt) + R"(], "t": [0, 0, 500]}}]}]})";
  const std::string line = R"({"image": "a.png", "detections": [{"object": "part", "score": 90,
      "box": [10, 10, 100, 100], "pose": {"R": [)" + mat(R_det) + R"(], "t": [3, 4, 500]}}]})";
  std::string one_line = line;
  for (auto& ch : one_line) if (ch == '\n') ch = ' ';
  const auto r = evaluate(boxesGt(dir, gt.c_str()), dets(one_line + "\n"));
  const auto& m = object(r, "part");
  EXPECT_EQ(m.pose_pairs, 1);
  EXPECT_NEAR(m.rot_err_median_deg, 10.0, 1e-6);
  EXPECT_NEAR(m.trans_err_median_mm, 5.0, 1e-9);
  EXPECT_NEAR(m.trans_err_mean_mm, 5.0, 1e-9);
}

TEST(EvalEvaluate, SummaryJsonHasTheDocumentedShape) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("part", 90, 10, 10, 100, 100) + "]}\n"));
  const auto j = summaryJson(r);
  ASSERT_TRUE(j["objects"].contains("part"));
  for (const char* k : {"ap50", "ap70", "auc", "p_at_r50", "p_at_r70", "best_f1", "fppi", "rot_err_median_deg",
                        "trans_err_median_mm", "gt", "detections"})
    EXPECT_TRUE(j["objects"]["part"].contains(k)) << k;
  EXPECT_EQ(j["objects"]["part"]["ap50"].get<double>(), 1.0);
  EXPECT_TRUE(j["objects"]["part"]["rot_err_median_deg"].is_null());  // no poses given
  EXPECT_EQ(j["mean"]["gt"].get<int>(), 1);
}

TEST(EvalEvaluate, ReportFilesAreWritten) {
  TempDir dir;
  const auto r = evaluate(boxesGt(dir), dets(R"({"image": "a.png", "detections": [)" +
                                             det("part", 90, 10, 10, 100, 100) + ", " +
                                             det("part", 50, 300, 10, 100, 100) + "]}\n"));
  const std::string out = dir.path() + "/report";
  writeReport(r, out);
  for (const char* f : {"summary.md", "summary.json", "metrics.csv", "pr_part.csv", "pr_part.png", "pr_all.png"})
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
  std::ifstream csv(out + "/pr_part.csv");
  std::string header, first, second;
  std::getline(csv, header);
  std::getline(csv, first);
  std::getline(csv, second);
  EXPECT_EQ(header, "threshold,precision,recall,f1,tp,fp");
  EXPECT_EQ(second, "50.0000,0.500000,1.000000,0.666667,1,1");
  for (const auto& e : std::filesystem::directory_iterator(out))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}
