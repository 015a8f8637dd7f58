// GT and detection readers on tiny hand-made files, and their errors on malformed input.
#include "dtt/eval.hpp"
#include "eval_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

using namespace dtt::eval;
using dtt::eval::test::TempDir;

namespace {

// The message of the EvalError thrown by f, or "" when nothing is thrown.
template <typename F>
std::string errorOf(F f) {
  try {
    f();
  } catch (const EvalError& e) {
    return e.what();
  }
  return "";
}

// Hand-written detection lines may span source lines; a JSON line may not.
std::string oneLine(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

DetectionsFile parse(const std::string& text) {
  std::istringstream in(text);
  return parseDetections(in, "dets.jsonl");
}

const char* kGood = R"({"image": "a.png", "detections": [{"object": "part", "score": 90, "box": [1, 2, 3, 4]}]})";

// A two-image BOP scene: image 3 with objects 1 and 5, image 7 with object 1 (fully hidden).
void writeBopScene(const TempDir& dir, const std::string& scene = "test/000001") {
  dir.write(scene + "/scene_gt.json", R"({
    "3": [{"cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1], "cam_t_m2c": [10, 20, 500], "obj_id": 1},
          {"cam_R_m2c": [1, 0, 0, 0, -1, 0, 0, 0, -1], "cam_t_m2c": [0, 0, 800], "obj_id": 5}],
    "7": [{"cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1], "cam_t_m2c": [0, 0, 600], "obj_id": 1}]})");
  dir.write(scene + "/scene_gt_info.json", R"({
    "3": [{"bbox_obj": [100, 100, 50, 60], "bbox_visib": [110, 100, 40, 60], "visib_fract": 0.8},
          {"bbox_obj": [300, 200, 80, 80], "bbox_visib": [300, 200, 80, 80], "visib_fract": 1.0}],
    "7": [{"bbox_obj": [10, 10, 30, 30], "bbox_visib": [-1, -1, -1, -1], "visib_fract": 0.0}]})");
}

}  // namespace

TEST(EvalReaders, DetectionLinesOfBothShapes) {
  const auto d = parse(std::string(kGood) + "\n\n" +
                       oneLine(R"({"pts": 0, "frame": 4, "width": 640, "height": 480, "objects": [
                           ]})") + "\n");
  ASSERT_EQ(d.frames.size(), 2u);
  EXPECT_EQ(d.frames[0].image, "a.png");
  EXPECT_EQ(d.frames[0].line, 1);
  ASSERT_EQ(d.frames[0].detections.size(), 1u);
  EXPECT_EQ(d.frames[0].detections[0].object, "part");
  EXPECT_DOUBLE_EQ(d.frames[0].detections[0].box.height, 4);
  EXPECT_EQ(d.frames[1].frame, 4);
  EXPECT_EQ(d.frames[1].line, 3);
}

TEST(EvalReaders, BadJsonNamesTheLine) {
  const std::string msg = errorOf([] { parse(std::string(kGood) + "\n" + kGood + "\n{\"image\": \"c.png\", \n"); });
  EXPECT_NE(msg.find("dets.jsonl:3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("invalid JSON"), std::string::npos) << msg;
}

TEST(EvalReaders, MissingFieldIsNamed) {
  const std::string msg =
      errorOf([] { parse(std::string(kGood) + "\n" + R"({"image": "b.png", "detections": [{"score": 1, "box": [1, 2, 3, 4]}]})"); });
  EXPECT_NE(msg.find("dets.jsonl:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("\"object\""), std::string::npos) << msg;
  const std::string no_list = errorOf([] { parse(R"({"image": "b.png"})"); });
  EXPECT_NE(no_list.find("dets.jsonl:1:"), std::string::npos) << no_list;
  EXPECT_NE(no_list.find("\"detections\""), std::string::npos) << no_list;
}

TEST(EvalReaders, WrongBoxLengthIsNamed) {
  const std::string msg =
      errorOf([] { parse(R"({"image": "b.png", "detections": [{"object": "p", "score": 1, "box": [1, 2, 3]}]})"); });
  EXPECT_NE(msg.find("dets.jsonl:1:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("\"box\""), std::string::npos) << msg;
  const std::string neg =
      errorOf([] { parse(R"({"image": "b.png", "detections": [{"object": "p", "score": 1, "box": [1, 2, -3, 4]}]})"); });
  EXPECT_NE(neg.find("\"box\""), std::string::npos) << neg;
  const std::string pose = errorOf([] {
    parse(std::string(kGood) + "\n" + R"({"image": "b.png", "detections": [{"object": "p", "score": 1, "box": [1, 2, 3, 4],)"
          R"( "pose": {"R": [1, 0, 0, 0, 1, 0, 0, 0, "x"], "t": [0, 0, 1]}}]})");
  });
  EXPECT_NE(pose.find("dets.jsonl:2:"), std::string::npos) << pose;
  EXPECT_NE(pose.find("\"pose\""), std::string::npos) << pose;
}

TEST(EvalReaders, DuplicateImageInDetectionsIsAnError) {
  TempDir dir;
  const auto gt = loadGroundTruth(dir.write("gt.json", R"({"images": []})"));
  const std::string msg = errorOf([&] { evaluate(gt, parse(std::string(kGood) + "\n" + kGood + "\n")); });
  EXPECT_NE(msg.find("dets.jsonl:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 1"), std::string::npos) << msg;
}

TEST(EvalReaders, VotPolygonsAndRectangles) {
  TempDir dir;
  dir.write("seq/groundtruth.txt",
            "492.0,463.0,539.0,463.0,539.0,417.0,492.0,417.0\n"
            "10,20,30,40\n"
            "nan,nan,nan,nan\n"
            "0,0,0,0,0,0,0,0\n");
  EXPECT_EQ(detectGtFormat(dir.path() + "/seq"), GtFormat::Vot);
  const auto gt = loadGroundTruth(dir.path() + "/seq");
  ASSERT_EQ(gt.images.size(), 4u);
  ASSERT_EQ(gt.images.at("0").size(), 1u);
  const cv::Rect2d b = gt.images.at("0")[0].box;  // the axis-aligned box of the polygon
  EXPECT_DOUBLE_EQ(b.x, 492);
  EXPECT_DOUBLE_EQ(b.y, 417);
  EXPECT_DOUBLE_EQ(b.width, 47);
  EXPECT_DOUBLE_EQ(b.height, 46);
  EXPECT_DOUBLE_EQ(gt.images.at("1")[0].box.width, 30);
  EXPECT_TRUE(gt.images.at("2").empty());  // target absent
  EXPECT_TRUE(gt.images.at("3").empty());

  // Line order is the frame order; any detection name matches the target.
  const auto r = evaluate(gt, parse(R"({"image": "1.jpg", "detections": [{"object": "ball", "score": 80, "box": [492, 417, 47, 46]}]})" "\n"
                                    R"({"frame": 1, "objects": [{"object": "ball", "score": 70, "box": [40, 20, 30, 40]}]})" "\n"));
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_EQ(r.objects[0].name, "ball");
  EXPECT_EQ(r.objects[0].gt, 2);
  EXPECT_DOUBLE_EQ(r.objects[0].ap50, 0.5);
}

TEST(EvalReaders, VotBadLineIsNamed) {
  TempDir dir;
  const std::string p = dir.write("groundtruth.txt", "1,2,3,4\n1,2,3,4,5\n");
  const std::string msg = errorOf([&] { loadGroundTruth(p); });
  EXPECT_NE(msg.find("groundtruth.txt:2:"), std::string::npos) << msg;
  const std::string p2 = dir.write("g2.txt", "1,2,3,4\n1,2,x,4\n");
  EXPECT_NE(errorOf([&] { loadGroundTruth(p2); }).find("g2.txt:2:"), std::string::npos);
}

TEST(EvalReaders, BopScene) {
  TempDir dir;
  writeBopScene(dir);
  const std::string scene = dir.path() + "/test/000001";
  EXPECT_EQ(detectGtFormat(scene), GtFormat::Bop);
  const auto gt = loadGroundTruth(scene);
  ASSERT_EQ(gt.images.size(), 2u);
  const auto& im3 = gt.images.at("3");
  ASSERT_EQ(im3.size(), 2u);
  EXPECT_EQ(im3[0].obj_id, 1);
  EXPECT_DOUBLE_EQ(im3[0].box.x, 110);  // bbox_visib by default
  EXPECT_DOUBLE_EQ(im3[0].visib_fract, 0.8);
  EXPECT_TRUE(im3[1].pose.valid);
  EXPECT_DOUBLE_EQ(im3[1].pose.R(1, 1), -1);
  EXPECT_DOUBLE_EQ(im3[1].pose.t[2], 800);
  EXPECT_EQ(gt.aliases.at(1).front(), "ape");  // LM-O names built in
  EXPECT_EQ(gt.aliases.at(1)[1], "obj_000001");

  GtOptions full;
  full.bbox = BoxKind::Full;
  EXPECT_DOUBLE_EQ(loadGroundTruth(scene + "/scene_gt.json", full).images.at("3")[0].box.x, 100);

  // Image id from the file name; obj_000005 is accepted for "can" and becomes the reported name.
  const auto r = evaluate(gt, parse(oneLine(
      R"({"image": "rgb/000003.png", "detections": [{"object": "ape", "score": 90, "box": [110, 100, 40, 60]},
          {"object": "obj_000005", "score": 80, "box": [300, 200, 80, 80]}]})")));
  ASSERT_EQ(r.objects.size(), 2u);
  EXPECT_EQ(r.objects[0].name, "ape");
  EXPECT_EQ(r.objects[1].name, "obj_000005");
  EXPECT_DOUBLE_EQ(r.objects[0].ap50, 1.0);
  EXPECT_DOUBLE_EQ(r.objects[1].ap50, 1.0);
  EXPECT_EQ(r.images, 1);

  // Image 7's instance is fully hidden (empty bbox_visib): never counted as a miss.
  const auto r7 = evaluate(gt, parse(R"({"image": "000007.png", "detections": []})"));
  ASSERT_EQ(r7.objects.size(), 1u);
  EXPECT_EQ(r7.objects[0].gt, 0);
  EXPECT_EQ(r7.objects[0].difficult, 1);
}

TEST(EvalReaders, BopNamesFile) {
  TempDir dir;
  writeBopScene(dir);
  GtOptions o;
  o.names_file = dir.write("names.json", R"({"1": "monkey"})");
  const auto gt = loadGroundTruth(dir.path() + "/test/000001", o);
  EXPECT_EQ(gt.aliases.at(1).front(), "monkey");
  EXPECT_EQ(gt.aliases.at(5).front(), "obj_000005");
  o.names_file = dir.write("bad_names.json", R"({"one": "monkey"})");
  EXPECT_NE(errorOf([&] { loadGroundTruth(dir.path() + "/test/000001", o); }).find("bad_names.json"),
            std::string::npos);
}

// A continuous axis times 300 discrete symmetries is 108,000 transforms, which no real object has
// and which would make the pose metrics crawl: refused, naming the file and the object.
TEST(EvalReaders, TooManySymmetriesAreRefused) {
  TempDir dir;
  writeBopScene(dir);
  std::string discrete;
  for (int k = 0; k < 300; ++k) discrete += std::string(k ? "," : "") + "[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]";
  dir.write("models/models_info.json", R"({"5": {"diameter": 200, "symmetries_discrete": [)" + discrete +
                                           R"(], "symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]}})");
  const std::string e = errorOf([&] { loadGroundTruth(dir.path() + "/test/000001"); });
  EXPECT_NE(e.find("models_info.json: object 5: 300 discrete and 1 continuous"), std::string::npos) << e;
}

TEST(EvalReaders, BopSymmetriesFromModelsInfo) {
  TempDir dir;
  writeBopScene(dir);
  // Object 5 looks the same turned 180 deg about z.
  dir.write("models/models_info.json",
            R"({"1": {"diameter": 100}, "5": {"diameter": 200,
                "symmetries_discrete": [[-1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]]}})");
  const auto gt = loadGroundTruth(dir.path() + "/test/000001");
  ASSERT_EQ(gt.symmetries.count(5), 1u);
  EXPECT_EQ(gt.symmetries.count(1), 0u);
  // The detected pose is the GT pose turned by the symmetry: no error once symmetry is known.
  const auto r = evaluate(gt, parse(oneLine(
      R"({"image": "000003.png", "detections": [{"object": "can", "score": 80, "box": [300, 200, 80, 80],
          "pose": {"R": [-1, 0, 0, 0, 1, 0, 0, 0, -1], "t": [0, 0, 800]}}]})")));
  ASSERT_EQ(r.objects.size(), 2u);
  EXPECT_TRUE(r.symmetry_aware);
  EXPECT_EQ(r.objects[1].name, "can");
  EXPECT_EQ(r.objects[1].pose_pairs, 1);
  EXPECT_NEAR(r.objects[1].rot_err_median_deg, 0.0, 1e-6);

  GtOptions none;
  none.models_info = dir.write("empty_info.json", "{}");
  const auto r2 = evaluate(loadGroundTruth(dir.path() + "/test/000001", none), parse(oneLine(
      R"({"image": "000003.png", "detections": [{"object": "can", "score": 80, "box": [300, 200, 80, 80],
          "pose": {"R": [-1, 0, 0, 0, 1, 0, 0, 0, -1], "t": [0, 0, 800]}}]})")));
  EXPECT_NEAR(r2.objects[1].rot_err_median_deg, 180.0, 1e-6);
}

TEST(EvalReaders, BopFrameNumbersMapToSortedRgbFiles) {
  TempDir dir;
  writeBopScene(dir);
  dir.write("test/000001/rgb/000007.png", "");
  dir.write("test/000001/rgb/000003.png", "");
  const auto gt = loadGroundTruth(dir.path() + "/test/000001");
  const auto r = evaluate(gt, parse(
      R"({"frame": 0, "objects": [{"object": "ape", "score": 90, "box": [110, 100, 40, 60]}]})" "\n"
      R"({"frame": 1, "objects": []})" "\n"));
  EXPECT_EQ(r.images, 2);
  ASSERT_EQ(r.objects.size(), 2u);
  EXPECT_EQ(r.objects[0].name, "ape");
  EXPECT_EQ(r.objects[0].gt, 1);  // image 3's ape; image 7's is hidden
  EXPECT_DOUBLE_EQ(r.objects[0].ap50, 1.0);
  const std::string msg = errorOf([&] { evaluate(gt, parse("\n" R"({"frame": 2, "objects": []})")); });
  EXPECT_NE(msg.find("dets.jsonl:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("frame 2"), std::string::npos) << msg;
}

TEST(EvalReaders, BopMalformedFilesAreNamed) {
  TempDir dir;
  writeBopScene(dir);
  const std::string scene = dir.path() + "/test/000001";
  dir.write("test/000001/scene_gt_info.json", "{\n  \"3\": [\n  {\"bbox_visib\": [1, 2, 3]}, {}\n  ]\n}\n");
  std::string msg = errorOf([&] { loadGroundTruth(scene); });
  EXPECT_NE(msg.find("scene_gt_info.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("\"bbox_visib\""), std::string::npos) << msg;

  dir.write("test/000001/scene_gt_info.json", "{\n  \"3\": [\n  {\"bbox_visib\": [1, 2, 3, 4]},, {}\n  ]\n}\n");
  msg = errorOf([&] { loadGroundTruth(scene); });
  EXPECT_NE(msg.find("scene_gt_info.json:3:"), std::string::npos) << msg;

  writeBopScene(dir);
  dir.write("test/000001/scene_gt.json", R"({"3": [{"cam_R_m2c": [1, 0, 0], "cam_t_m2c": [0, 0, 1], "obj_id": 1},
      {"cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1], "cam_t_m2c": [0, 0, 1], "obj_id": 5}],
      "7": [{"cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1], "cam_t_m2c": [0, 0, 1], "obj_id": 1}]})");
  msg = errorOf([&] { loadGroundTruth(scene); });
  EXPECT_NE(msg.find("scene_gt.json: image \"3\", instance 0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("\"cam_R_m2c\""), std::string::npos) << msg;
}

TEST(EvalReaders, JsonBoxListErrorsAreNamed) {
  TempDir dir;
  const std::string p = dir.write("gt.json", R"({"images": [{"image": "a.png", "objects": [{"object": "x"}]}]})");
  const std::string msg = errorOf([&] { loadGroundTruth(p); });
  EXPECT_NE(msg.find("gt.json: images[0].objects[0]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("\"box\""), std::string::npos) << msg;
  EXPECT_NE(errorOf([&] { loadGroundTruth(dir.write("x.json", R"({"pictures": []})")); }).find("\"images\""),
            std::string::npos);
  EXPECT_NE(errorOf([&] { loadGroundTruth(dir.path() + "/nothing-here"); }).find("nothing-here"), std::string::npos);
}
