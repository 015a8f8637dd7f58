// Replay of a real recorded sequence (VOT2015 ball1): learn the ball from frame 1's box, replay
// all 105 frames through multifilesrc ! jpegdec ! ... ! dttjson and score the share of frames
// whose best detection has IoU >= 0.5 with the ground truth.
#include "gst_test_util.hpp"

#include "dtt/detection_json.hpp"
#include "dtt/train.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <sstream>

using namespace dtt::test;

namespace {

// Axis-aligned boxes of the ground-truth polygons, one per frame.
std::vector<cv::Rect2d> readGroundTruth(const std::string& path) {
  std::vector<cv::Rect2d> boxes;
  std::ifstream f(path);
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    std::stringstream in(line);
    std::vector<double> v;
    std::string part;
    while (std::getline(in, part, ',')) v.push_back(std::stod(part));
    if (v.size() != 8) ADD_FAILURE() << path << ":" << n << ": expected 8 numbers, got " << v.size();
    if (v.size() < 8) continue;
    double x0 = v[0], x1 = v[0], y0 = v[1], y1 = v[1];
    for (int i = 0; i < 8; i += 2) {
      x0 = std::min(x0, v[i]);
      x1 = std::max(x1, v[i]);
      y0 = std::min(y0, v[i + 1]);
      y1 = std::max(y1, v[i + 1]);
    }
    boxes.emplace_back(x0, y0, x1 - x0, y1 - y0);
  }
  return boxes;
}

struct Replay {
  int frames = 0, hits = 0, detected = 0;
};

// Frames `first`..`last` (1-based) through dttgradient ! dttmatch ! dttnms ! dttjson; each
// frame's best detection scored against the ground truth.
Replay replay(const std::string& seq, const std::string& model_path, int first, int last,
              const std::vector<cv::Rect2d>& truth) {
  Replay r;
  const std::string json = scratchDir() + "/ball1-" + std::to_string(first) + ".jsonl";
  const std::string desc = "multifilesrc location=" + seq + "/imgs/%08d.jpg start-index=" + std::to_string(first) +
                           " stop-index=" + std::to_string(last) +
                           " caps=image/jpeg,framerate=30/1 ! jpegdec ! videoconvert ! video/x-raw,format=BGR ! "
                           "dttgradient ! dttmatch model=" + model_path + " threshold=50 max-detections=1 threads=2 ! "
                           "dttnms mode=across-objects ! dttjson location=" + json + " ! fakesink sync=false";
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(desc.c_str(), &err);
  EXPECT_EQ(err, nullptr) << err->message;
  if (!pipe) return r;
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  EXPECT_EQ(runToEos(pipe, 200), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  std::ifstream f(json);
  std::string line;
  while (std::getline(f, line)) {
    const auto j = nlohmann::json::parse(line);
    const size_t i = j["frame"].get<size_t>() + static_cast<size_t>(first - 1);
    EXPECT_LT(i, truth.size());
    if (i >= truth.size()) break;
    double best_score = -1, best_iou = 0;
    for (const auto& o : j["objects"]) {
      const auto d = dtt::recordFromJson(o);
      if (d.score > best_score) {
        best_score = d.score;
        best_iou = iou(d.box, truth[i]);
      }
    }
    r.detected += best_score >= 0;
    r.hits += best_iou >= 0.5;
    ++r.frames;
  }
  return r;
}

}  // namespace

TEST(VotReplay, Ball1FromFirstFrameBox) {
  const std::string seq = dataDir() + "/vot/ball1";
  const std::vector<cv::Rect2d> truth = readGroundTruth(seq + "/groundtruth.txt");
  ASSERT_EQ(truth.size(), 105u) << "missing or short " << seq << "/groundtruth.txt (set DTT_DATA)";
  const cv::Mat first = cv::imread(seq + "/imgs/00000001.jpg", cv::IMREAD_COLOR);
  ASSERT_FALSE(first.empty()) << "cannot read " << seq << "/imgs/00000001.jpg";

  // The model: the frame-1 box is the mask (no hand segmentation); in-plane rotations because
  // the ball spins. Settings are the trainer's defaults, not tuned to this sequence.
  dtt::Model model;
  const int id = model.addObject("ball", seq + "/imgs/00000001.jpg");
  cv::Mat mask = cv::Mat::zeros(first.size(), CV_8U);
  const cv::Rect box0 = cv::Rect(truth[0]) & cv::Rect(0, 0, first.cols, first.rows);
  mask(box0).setTo(255);
  dtt::TrainOptions opt;
  opt.rotations = {0, 345, 15};
  const auto stats = dtt::trainFromImage(model, id, first, mask, opt);
  ASSERT_GT(stats.kept, 0);
  const std::string model_path = scratchDir() + "/ball.dtt";
  dtt::saveModel(model, model_path);

  // Scored like a single-target tracker: the best detection of each frame. threshold=50 only
  // makes sure every frame yields its best candidate (the top-1 does not depend on the
  // threshold above that), max-detections=1 keeps just that one.
  const Replay r = replay(seq, model_path, 1, 105, truth);
  ASSERT_EQ(r.frames, 105);
  const double share = double(r.hits) / r.frames;
  std::printf("vot/ball1: %d templates; %d of %d frames with IoU >= 0.5 (%.1f%%), %d frames with a detection\n",
              stats.kept, r.hits, r.frames, 100.0 * share, r.detected);
  RecordProperty("iou50_share", std::to_string(share));
  // Floor: frame 1 itself and its neighbours must be found (the ball barely moves there), and
  // the detector must do far better than chance (a box of the ball's size placed at random in a
  // 1280x720 frame overlaps it at IoU >= 0.5 well under 1% of the time).
  EXPECT_GE(share, 0.20);
}

// Online learning on the same sequence (issue 13): dttlearn learns the ball from frames 1-30
// with the regions of groundtruth.txt (its polygons as masks), then the model detects it in
// frames 31-105, which it never saw.
TEST(VotReplay, Ball1LearntOnlineFromFrames1To30) {
  const std::string seq = dataDir() + "/vot/ball1";
  const std::vector<cv::Rect2d> truth = readGroundTruth(seq + "/groundtruth.txt");
  ASSERT_EQ(truth.size(), 105u) << "missing or short " << seq << "/groundtruth.txt (set DTT_DATA)";
  const std::string model_path = scratchDir() + "/ball-online.dtt";
  std::remove(model_path.c_str());
  const std::string learn = "multifilesrc location=" + seq + "/imgs/%08d.jpg start-index=1 stop-index=30 "
                            "caps=image/jpeg,framerate=30/1 ! jpegdec ! videoconvert ! video/x-raw,format=BGR ! "
                            "dttlearn object=ball region-source=file regions=" + seq + "/groundtruth.txt model=" +
                            model_path + " ! fakesink sync=false";
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(learn.c_str(), &err);
  ASSERT_EQ(err, nullptr) << err->message;
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  ASSERT_EQ(runToEos(pipe, 120), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  const dtt::Model model = dtt::loadModel(model_path);
  const int templates = model.templateCount(0);
  ASSERT_GT(templates, 0);

  const Replay r = replay(seq, model_path, 31, 105, truth);
  ASSERT_EQ(r.frames, 75);
  const double share = double(r.hits) / r.frames;
  std::printf("vot/ball1 online: %d templates from frames 1-30; %d of %d held-out frames (31-105) with IoU >= 0.5 "
              "(%.1f%%)\n",
              templates, r.hits, r.frames, 100.0 * share);
  RecordProperty("online_iou50_share", std::to_string(share));
  // The same floor as the one-frame model: far above chance (well under 1 %).
  EXPECT_GE(share, 0.20);
}
