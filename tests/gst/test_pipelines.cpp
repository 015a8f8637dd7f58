// Pipeline tests: a recorded clip with ground truth, hot swap while PLAYING, a tee sharing one
// pyramid, a corrupt model, a resolution change, EOS and a flushing seek.
#include "gst_test_util.hpp"

#include "dtt/detection_json.hpp"
#include "dtt/gst/detections.hpp"
#include "dtt/gst/ranking_meta.h"
#include "dtt/matcher.hpp"
#include "dtt/model.hpp"

#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <map>
#include <set>
#include <thread>

using namespace dtt::test;

namespace {

constexpr int kFps = 10;
constexpr int kClipFrames = 16;
const cv::Size kSize(320, 240);

// Ground truth of the clip: the arrow moves on a line; frames 5 and 11 have no object.
bool hasObject(int i) { return i != 5 && i != 11; }
cv::Point arrowAt(int i) { return {20 + 13 * i, 40 + 7 * i}; }

std::string arrowModel() {
  static const std::string p = makeModel(scratchDir() + "/arrow.dtt", {0});
  return p;
}
std::string crossModel() {
  static const std::string p = makeModel(scratchDir() + "/cross.dtt", {1});
  return p;
}

void pushBgr(GstElement* appsrc, const cv::Mat& bgr, int index) {
  GstBuffer* buf = frameBuffer(bgr, GST_VIDEO_FORMAT_BGR);
  GST_BUFFER_PTS(buf) = gst_util_uint64_scale(index, GST_SECOND, kFps);
  GST_BUFFER_DURATION(buf) = GST_SECOND / kFps;
  ASSERT_EQ(gst_app_src_push_buffer(GST_APP_SRC(appsrc), buf), GST_FLOW_OK);
}

// Encodes the ground-truth clip as MJPEG in AVI once.
std::string clipPath() {
  static std::string path;
  if (!path.empty()) return path;
  const std::string p = scratchDir() + "/clip.avi";
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width,
                            kSize.height, kFps) + "\" ! videoconvert ! jpegenc quality=92 ! avimux ! filesink location=" + p);
  GstElement* src = byName(pipe, "src");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  for (int i = 0; i < kClipFrames; ++i) {
    const std::vector<cv::Point> at = hasObject(i) ? std::vector<cv::Point>{arrowAt(i)} : std::vector<cv::Point>{};
    pushBgr(src, makeFrame(kSize, at, 100 + i), i);
  }
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  EXPECT_EQ(runToEos(pipe), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(pipe);
  path = p;
  return path;
}

std::vector<nlohmann::json> readLines(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

// Checks one JSON line against the clip's ground truth; returns true when it agrees.
void checkAgainstTruth(const nlohmann::json& line) {
  const int i = static_cast<int>(std::lround(line["pts"].get<double>() * kFps / GST_SECOND));
  ASSERT_GE(i, 0);
  ASSERT_LT(i, kClipFrames);
  const auto& objs = line["objects"];
  if (!hasObject(i)) {
    EXPECT_EQ(objs.size(), 0u) << "frame " << i << ": " << line.dump();
    return;
  }
  ASSERT_EQ(objs.size(), 1u) << "frame " << i << ": " << line.dump();
  const auto rec = dtt::recordFromJson(objs[0]);
  EXPECT_EQ(rec.object, "arrow");
  EXPECT_GE(iou(rec.box, objectBox(0, arrowAt(i))), 0.8f) << "frame " << i << ": " << line.dump();
}

}  // namespace

TEST(Pipeline, EncodedClipMatchesGroundTruth) {
  const std::string json = scratchDir() + "/clip.jsonl";
  GstElement* pipe = launch("filesrc location=" + clipPath() +
                            " ! decodebin ! videoconvert ! dttgradient ! dttmatch model=" + arrowModel() +
                            " ! dttnms mode=across-objects ! dttjson location=" + json + " ! fakesink");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  EXPECT_EQ(runToEos(pipe), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  const auto lines = readLines(json);
  ASSERT_EQ(lines.size(), static_cast<size_t>(kClipFrames));
  for (size_t k = 0; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k]["frame"], k);
    EXPECT_EQ(lines[k]["width"], kSize.width);
    checkAgainstTruth(lines[k]);
  }
}

TEST(Pipeline, FlushingSeekThenEos) {
  const std::string json = scratchDir() + "/seek.jsonl";
  GstElement* pipe = launch("filesrc location=" + clipPath() +
                            " ! decodebin ! videoconvert ! dttgradient ! dttmatch model=" + arrowModel() +
                            " ! dttnms mode=across-objects ! dttjson location=" + json + " ! fakesink sync=false");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  ASSERT_EQ(gst_element_get_state(pipe, nullptr, nullptr, 10 * GST_SECOND), GST_STATE_CHANGE_SUCCESS);
  const gint64 to = gst_util_uint64_scale(9, GST_SECOND, kFps);
  ASSERT_TRUE(gst_element_seek_simple(pipe, GST_FORMAT_TIME,
                                      static_cast<GstSeekFlags>(GST_SEEK_FLAG_FLUSH | GST_SEEK_FLAG_ACCURATE), to));
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  EXPECT_EQ(runToEos(pipe), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  const auto lines = readLines(json);
  ASSERT_FALSE(lines.empty());
  // After the flush the last frames arrive in order up to the end of the clip.
  EXPECT_EQ(std::lround(lines.back()["pts"].get<double>() * kFps / GST_SECOND), kClipFrames - 1);
  int after_seek = 0;
  for (const auto& l : lines) {
    checkAgainstTruth(l);
    if (l["pts"].get<double>() >= to) ++after_seek;
  }
  EXPECT_EQ(after_seek, kClipFrames - 9);
}

TEST(Pipeline, HotSwapWhilePlayingDropsNoFrames) {
  constexpr int kFrames = 40;
  GstElement* pipe = launch("appsrc name=src format=time block=true max-bytes=1000000 caps=\"" +
                            rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width, kSize.height, kFps) +
                            "\" ! dttgradient ! dttmatch name=m threshold=85 model=" + arrowModel() +
                            " ! dttnms ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  GstElement* m = byName(pipe, "m");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::atomic<bool> stop{false};
  std::thread pusher([&]() {
    for (int i = 0; i < kFrames; ++i) pushBgr(src, makeFrame(kSize, {{40, 60}, {180, 120}}, 300 + i, {0, 1}), i);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  });
  // Another thread keeps changing mutable settings while frames flow.
  std::thread fiddler([&]() {
    for (int k = 0; !stop; ++k) {
      g_object_set(m, "threads", 1 + k % 2, "max-detections", k % 2 ? 0 : 5, nullptr);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  std::vector<std::string> seen;
  int received = 0;
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    const auto dets = dtt::gst::dttDetections(gst_sample_get_buffer(s));
    std::string names;
    for (const auto& d : dets) names += std::string(d.object) + ";";
    seen.push_back(names);
    if (++received == 15) g_object_set(m, "model", crossModel().c_str(), nullptr);  // blocks while loading
    gst_sample_unref(s);
  }
  stop = true;
  pusher.join();
  fiddler.join();
  EXPECT_EQ(received, kFrames);
  guint64 swaps = 0;
  gchar* model = nullptr;
  g_object_get(m, "model-swaps", &swaps, "model", &model, nullptr);
  EXPECT_EQ(swaps, 1u);
  EXPECT_EQ(std::string(model), crossModel());
  g_free(model);
  // Before the swap only the arrow, after it only the cross; every frame has its detection.
  size_t first_cross = seen.size();
  for (size_t i = 0; i < seen.size(); ++i)
    if (seen[i] == "cross;") { first_cross = i; break; }
  ASSERT_LT(first_cross, seen.size());
  EXPECT_GE(first_cross, 15u);
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], i < first_cross ? "arrow;" : "cross;") << i;
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement* e : {src, sink, m, pipe}) gst_object_unref(e);
}

// Every mutable setting of dttmatch, dttnms and dttoverlay changed from two threads, and the model
// swapped (now and then to a missing file) from a third, while frames flow through a threaded
// matcher. The ThreadSanitizer build runs this test (scripts/hardening.sh).
TEST(Pipeline, SettingsAndSwapsFromOtherThreads) {
  constexpr int kFrames = 60;
  GstElement* pipe = launch("appsrc name=src format=time block=true max-bytes=1000000 caps=\"" +
                            rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width, kSize.height, kFps) +
                            "\" ! dttgradient ! dttmatch name=m threads=2 model=" + arrowModel() +
                            " ! dttnms name=n ! dttoverlay name=o model=" + arrowModel() +
                            " ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  GstElement* m = byName(pipe, "m");
  GstElement* n = byName(pipe, "n");
  GstElement* o = byName(pipe, "o");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::atomic<bool> stop{false};
  std::thread pusher([&]() {
    for (int i = 0; i < kFrames; ++i) pushBgr(src, makeFrame(kSize, {{40, 60}, {180, 120}}, 500 + i, {0, 1}), i);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  });
  std::thread matcher_settings([&]() {
    const char* refine[] = {"none", "fast", "full"};
    for (int k = 0; !stop; ++k) {
      g_object_set(m, "threads", 1 + k % 3, "threshold", 70.0f + k % 20, "max-detections", k % 4,
                   "interval", static_cast<guint>(1 + k % 3), "color-check", k % 5 ? 0.0f : 0.5f, "contour",
                   static_cast<gboolean>(k % 2), "min-fit", 0.3f + 0.1f * (k % 4), "calibrated",
                   static_cast<gboolean>(k % 3 != 0), nullptr);
      gst_util_set_object_arg(G_OBJECT(m), "refine", refine[k % 3]);
      gst_util_set_object_arg(G_OBJECT(m), "method", k % 2 ? "auto" : "exhaustive");
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  std::thread other_settings([&]() {
    const char* modes[] = {"per-object", "across-objects", "largest-wins"};
    const char* overlaps[] = {"box", "rbox", "mask"};
    const char* draws[] = {"box", "rbox+contour+label", "features+pose", "box+label"};
    for (int k = 0; !stop; ++k) {
      g_object_set(n, "iou-threshold", 0.1f * (k % 9), "max-detections", k % 3, nullptr);
      gst_util_set_object_arg(G_OBJECT(n), "mode", modes[k % 3]);
      gst_util_set_object_arg(G_OBJECT(n), "overlap", overlaps[(k / 3) % 3]);
      g_object_set(o, "thickness", 1 + k % 4, nullptr);
      gst_util_set_object_arg(G_OBJECT(o), "draw", draws[k % 4]);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  std::thread swapper([&]() {
    const std::string models[] = {crossModel(), arrowModel(), scratchDir() + "/no-such-model.dtt"};
    for (int k = 0; !stop; ++k) {
      g_object_set(m, "model", models[k % 3].c_str(), nullptr);  // a missing file keeps the old model
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  int received = 0, labelled = 0;
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    for (const auto& d : dtt::gst::dttDetections(gst_sample_get_buffer(s))) {
      const std::string name = d.object;
      EXPECT_TRUE(name == "arrow" || name == "cross") << name;
      ++labelled;
    }
    ++received;
    gst_sample_unref(s);
  }
  stop = true;
  for (std::thread* t : {&pusher, &matcher_settings, &other_settings, &swapper}) t->join();
  EXPECT_EQ(received, kFrames);
  EXPECT_GT(labelled, 0);
  guint64 swaps = 0;
  g_object_get(m, "model-swaps", &swaps, nullptr);
  EXPECT_GT(swaps, 1u);
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* err = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  EXPECT_EQ(err, nullptr) << "the pipeline posted an error";
  if (err) gst_message_unref(err);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement* e : {src, sink, m, n, o, pipe}) gst_object_unref(e);
}

// search=first-match: the objects in the order of `objects`, stopping at the first with a
// detection; all (the default) gives both.
TEST(Pipeline, FirstMatchSearchFollowsTheObjectsOrder) {
  const std::string both = makeModel(scratchDir() + "/arrow-cross.dtt", {0, 1});
  auto found = [&](const std::string& props) {
    GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width,
                              kSize.height, kFps) + "\" ! dttdetect threshold=85 model=" + both + " " + props +
                              " ! appsink name=sink sync=false");
    GstElement* src = byName(pipe, "src");
    GstElement* sink = byName(pipe, "sink");
    gst_element_set_state(pipe, GST_STATE_PLAYING);
    pushBgr(src, makeFrame(kSize, {{40, 60}, {180, 120}}, 77, {0, 1}), 0);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
    std::set<std::string> names;
    if (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
      for (const auto& d : dtt::gst::dttDetections(gst_sample_get_buffer(s))) names.insert(d.object);
      gst_sample_unref(s);
    }
    gst_element_set_state(pipe, GST_STATE_NULL);
    for (GstElement* e : {src, sink, pipe}) gst_object_unref(e);
    std::string out;
    for (const auto& n : names) out += n + ";";
    return out;
  };
  EXPECT_EQ(found(""), "arrow;cross;");
  EXPECT_EQ(found("search=first-match"), "arrow;");
  EXPECT_EQ(found("search=first-match objects=cross,arrow"), "cross;");
  EXPECT_EQ(found("search=all objects=cross,arrow"), "arrow;cross;");
}

TEST(RankingMeta, RoundTripAndCopies) {
  GstBuffer* buf = gst_buffer_new();
  const gchar* names[] = {"cross", "arrow"};
  const gdouble scores[] = {0.9, 0.1};
  ASSERT_TRUE(dtt_buffer_add_ranking(buf, nullptr, names, scores, 2));
  const GstVideoRectangle region = {10, 20, 30, 40};
  const gchar* one[] = {"arrow"};
  const gdouble one_score[] = {0.7};
  ASSERT_TRUE(dtt_buffer_add_ranking(buf, &region, one, one_score, 1));
  EXPECT_FALSE(dtt_buffer_add_ranking(buf, nullptr, nullptr, scores, 2)) << "names are required";
  GstBuffer* copy = gst_buffer_copy(buf);
  for (GstBuffer* b : {buf, copy}) {
    ASSERT_EQ(dtt_buffer_get_ranking_count(b), 2u);
    const gchar* got[4] = {};
    gdouble got_scores[4] = {};
    GstVideoRectangle r;
    gboolean whole = FALSE;
    ASSERT_EQ(dtt_buffer_get_ranking(b, 0, &r, &whole, got, got_scores, 4), 2u);
    EXPECT_TRUE(whole);
    EXPECT_STREQ(got[0], "cross");
    EXPECT_STREQ(got[1], "arrow");
    EXPECT_DOUBLE_EQ(got_scores[0], 0.9);
    ASSERT_EQ(dtt_buffer_get_ranking(b, 1, &r, &whole, got, got_scores, 1), 1u);
    EXPECT_FALSE(whole);
    EXPECT_EQ(r.x, 10);
    EXPECT_EQ(r.h, 40);
    EXPECT_STREQ(got[0], "arrow");
    EXPECT_EQ(dtt_buffer_get_ranking(b, 2, nullptr, nullptr, nullptr, nullptr, 0), 0u);
  }
  gst_buffer_unref(copy);
  gst_buffer_unref(buf);
  EXPECT_EQ(dtt_buffer_get_ranking_count(nullptr), 0u);
}

// A ranking on the buffer (an application's, here) orders first-match search; objects it leaves
// out come after it, names the model lacks are ignored.
TEST(Pipeline, FirstMatchFollowsTheRankingMeta) {
  const std::string both = makeModel(scratchDir() + "/arrow-cross.dtt", {0, 1});
  struct Case {
    std::vector<const gchar*> ranking;
    bool whole;
    std::string confidence;  // rank-confidence ("" = the default, 0.7)
    std::string expect;
    guint64 matched;
  };
  // Each object ranked 0.5: with rank-confidence 0 the first match ends the search; at the
  // default 0.7 the first object's 0.5 is not enough, so the second is tried too.
  const Case cases[] = {{{"cross", "arrow"}, true, "0", "cross;", 1},
                        {{"arrow", "cross"}, true, "0", "arrow;", 1},
                        {{"cross", "arrow"}, true, "", "arrow;cross;", 2},
                        {{"unicorn", "cross"}, true, "", "cross;", 1},
                        {{"cross"}, false, "", "cross;", 1},
                        {{}, true, "", "arrow;", 1}};
  for (const Case& c : cases) {
    GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width,
                              kSize.height, kFps) + "\" ! dttdetect name=d threshold=85 search=first-match " +
                              (c.confidence.empty() ? "" : "rank-confidence=" + c.confidence + " ") + "model=" + both +
                              " ! appsink name=sink sync=false");
    GstElement* src = byName(pipe, "src");
    GstElement* sink = byName(pipe, "sink");
    GstElement* d = byName(pipe, "d");
    gst_element_set_state(pipe, GST_STATE_PLAYING);
    GstBuffer* buf = frameBuffer(makeFrame(kSize, {{40, 60}, {180, 120}}, 77, {0, 1}), GST_VIDEO_FORMAT_BGR);
    std::vector<gdouble> scores(c.ranking.size(), 0.5);
    const GstVideoRectangle region = {170, 110, 100, 100};  // around the cross
    ASSERT_TRUE(dtt_buffer_add_ranking(buf, c.whole ? nullptr : &region, c.ranking.data(), scores.data(),
                                       static_cast<guint>(c.ranking.size())));
    GST_BUFFER_PTS(buf) = 0;
    ASSERT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), buf), GST_FLOW_OK);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
    std::set<std::string> names;
    if (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
      for (const auto& det : dtt::gst::dttDetections(gst_sample_get_buffer(s))) names.insert(det.object);
      gst_sample_unref(s);
    }
    std::string got;
    for (const auto& n : names) got += n + ";";
    EXPECT_EQ(got, c.expect) << (c.ranking.empty() ? "(empty ranking)" : c.ranking[0]);
    GstElement* match = gst_bin_get_by_name(GST_BIN(d), "match");
    guint64 matched = 0;
    g_object_get(match, "objects-matched", &matched, nullptr);
    EXPECT_EQ(matched, c.matched) << got;
    gst_object_unref(match);
    gst_element_set_state(pipe, GST_STATE_NULL);
    for (GstElement* e : {src, sink, d, pipe}) gst_object_unref(e);
  }
}

// Without dttgradient, dttmatch builds the maps of the ranked regions' search area only: the same
// detections, in frame coordinates, as from dttgradient's whole-frame maps.
TEST(Pipeline, RegionMapsGiveTheWholeFramesDetections) {
  const std::string both = makeModel(scratchDir() + "/arrow-cross.dtt", {0, 1});
  const cv::Size size(480, 360);  // room beside the regions' search area
  const cv::Mat frame = makeFrame(size, {{40, 60}, {330, 230}}, 79, {0, 1});
  auto run = [&](const std::string& search, bool gradient, const GstVideoRectangle& region, guint64* own) {
    GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, size.width,
                              size.height, kFps) + "\" ! " + (gradient ? "dttgradient model=" + both + " ! " : "") +
                              "dttmatch name=m threshold=70 search=" + search + " model=" + both +
                              " ! appsink name=sink sync=false");
    GstElement* src = byName(pipe, "src");
    GstElement* sink = byName(pipe, "sink");
    GstElement* m = byName(pipe, "m");
    gst_element_set_state(pipe, GST_STATE_PLAYING);
    GstBuffer* buf = frameBuffer(frame, GST_VIDEO_FORMAT_BGR);
    const gchar* names[] = {"cross", "arrow"};
    const gdouble scores[] = {0.5, 0.5};
    EXPECT_TRUE(dtt_buffer_add_ranking(buf, &region, names, scores, 2));
    GST_BUFFER_PTS(buf) = 0;
    EXPECT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), buf), GST_FLOW_OK);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
    std::vector<std::string> got;
    if (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
      for (const auto& d : dtt::gst::dttDetections(gst_sample_get_buffer(s)))
        got.push_back(std::string(d.object) + " " + std::to_string(d.x) + "," + std::to_string(d.y) + " " +
                      std::to_string(d.width) + "x" + std::to_string(d.height) + " " + std::to_string(d.score));
      gst_sample_unref(s);
    }
    g_object_get(m, "pyramids-computed", own, nullptr);
    gst_element_set_state(pipe, GST_STATE_NULL);
    for (GstElement* e : {src, sink, m, pipe}) gst_object_unref(e);
    std::sort(got.begin(), got.end());
    return got;
  };
  for (const std::string search : {"first-match", "ranked"})
    for (const GstVideoRectangle region : {GstVideoRectangle{320, 220, 110, 100}, GstVideoRectangle{20, 40, 110, 100}}) {
      guint64 own_full = 0, own_part = 0;
      const auto full = run(search, true, region, &own_full);
      const auto part = run(search, false, region, &own_part);
      EXPECT_EQ(own_full, 0u) << "dttgradient's maps";
      EXPECT_EQ(own_part, 1u) << "dttmatch's own";
      ASSERT_FALSE(full.empty()) << search << " around " << region.x << "," << region.y;
      EXPECT_EQ(part, full) << search << " around " << region.x << "," << region.y;
    }
  const dtt::Model model = dtt::loadModel(both);
  for (const cv::Rect2d region : {cv::Rect2d(320, 220, 110, 100), cv::Rect2d(20, 40, 110, 100)})
    EXPECT_LT(dtt::searchArea(model, size, {region}).area(), size.area()) << "each region needs only part of the frame";
}

// search=ranked: in each ranked region only the objects its ranking lists; no ranking = all.
TEST(Pipeline, RankedSearchKeepsTheRankedObjectsInTheirRegions) {
  const std::string both = makeModel(scratchDir() + "/arrow-cross.dtt", {0, 1});
  const cv::Mat frame = makeFrame(kSize, {{40, 60}, {180, 120}}, 78, {0, 1});
  struct Ranking {
    std::vector<const gchar*> objects;
    std::string around;  // the object whose all-search box is the region ("" = whole frame)
  };
  auto run = [&](const std::string& search, const std::vector<Ranking>& rankings,
                 std::map<std::string, cv::Rect>* boxes) {
    GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width,
                              kSize.height, kFps) + "\" ! dttdetect threshold=85 search=" + search + " model=" + both +
                              " ! appsink name=sink sync=false");
    GstElement* src = byName(pipe, "src");
    GstElement* sink = byName(pipe, "sink");
    gst_element_set_state(pipe, GST_STATE_PLAYING);
    GstBuffer* buf = frameBuffer(frame, GST_VIDEO_FORMAT_BGR);
    for (const Ranking& r : rankings) {
      std::vector<gdouble> scores(r.objects.size(), 0.9);
      GstVideoRectangle region{0, 0, 0, 0};
      if (!r.around.empty()) {
        const cv::Rect b = boxes->at(r.around);
        region = {b.x, b.y, b.width, b.height};
      }
      EXPECT_TRUE(dtt_buffer_add_ranking(buf, r.around.empty() ? nullptr : &region, r.objects.data(), scores.data(),
                                         static_cast<guint>(r.objects.size())));
    }
    GST_BUFFER_PTS(buf) = 0;
    EXPECT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), buf), GST_FLOW_OK);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
    std::set<std::string> names;
    if (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
      for (const auto& det : dtt::gst::dttDetections(gst_sample_get_buffer(s))) {
        names.insert(det.object);
        if (boxes && rankings.empty()) (*boxes)[det.object] = cv::Rect(det.x, det.y, det.width, det.height);
      }
      gst_sample_unref(s);
    }
    gst_element_set_state(pipe, GST_STATE_NULL);
    for (GstElement* e : {src, sink, pipe}) gst_object_unref(e);
    std::string got;
    for (const auto& n : names) got += n + ";";
    return got;
  };
  std::map<std::string, cv::Rect> boxes;
  ASSERT_EQ(run("all", {}, &boxes), "arrow;cross;");
  EXPECT_EQ(run("ranked", {}, &boxes), "arrow;cross;") << "no ranking: as all";
  EXPECT_EQ(run("ranked", {{{"arrow"}, "arrow"}}, &boxes), "arrow;");
  EXPECT_EQ(run("ranked", {{{"cross"}, "arrow"}}, &boxes), "") << "the cross lies outside the region ranked cross";
  EXPECT_EQ(run("ranked", {{{"arrow"}, "arrow"}, {{"cross"}, "cross"}}, &boxes), "arrow;cross;");
  EXPECT_EQ(run("ranked", {{{"cross"}, ""}}, &boxes), "cross;") << "a whole-frame ranking holds every region";
  EXPECT_EQ(run("ranked", {{{"unicorn"}, ""}}, &boxes), "") << "a ranking of none of the model's objects";
}

TEST(Pipeline, TeeWithTwoMatchersSharesOnePyramid) {
  constexpr int kFrames = 10;
  GstElement* pipe = launch(
      "appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width, kSize.height, kFps) +
      "\" ! dttgradient name=g ! tee name=t "
      "t. ! queue ! dttmatch name=m1 model=" + arrowModel() + " ! dttnms ! appsink name=s1 sync=false "
      "t. ! queue ! dttmatch name=m2 model=" + crossModel() + " ! dttnms ! appsink name=s2 sync=false");
  GstElement* src = byName(pipe, "src");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  for (int i = 0; i < kFrames; ++i) pushBgr(src, makeFrame(kSize, {{40, 60}, {180, 120}}, 400 + i, {0, 1}), i);
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  int counts[2] = {0, 0};
  const char* names[2] = {"arrow", "cross"};
  for (int b = 0; b < 2; ++b) {
    GstElement* sink = byName(pipe, b == 0 ? "s1" : "s2");
    while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
      const auto dets = dtt::gst::dttDetections(gst_sample_get_buffer(s));
      EXPECT_EQ(dets.size(), 1u);
      for (const auto& d : dets) EXPECT_STREQ(d.object, names[b]);
      ++counts[b];
      gst_sample_unref(s);
    }
    gst_object_unref(sink);
  }
  EXPECT_EQ(counts[0], kFrames);
  EXPECT_EQ(counts[1], kFrames);
  GstElement* g = byName(pipe, "g");
  guint64 computed = 0;
  g_object_get(g, "pyramids-computed", &computed, nullptr);
  EXPECT_EQ(computed, static_cast<guint64>(kFrames));
  for (const char* name : {"m1", "m2"}) {
    GstElement* m = byName(pipe, name);
    guint64 own = 0, shared = 0;
    g_object_get(m, "pyramids-computed", &own, "pyramids-shared", &shared, nullptr);
    EXPECT_EQ(own, 0u) << name;
    EXPECT_EQ(shared, static_cast<guint64>(kFrames)) << name;
    gst_object_unref(m);
  }
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(g);
  gst_object_unref(src);
  gst_object_unref(pipe);
}

TEST(Pipeline, CorruptModelGivesCleanError) {
  const std::string bad = scratchDir() + "/garbage.dtt";
  std::ofstream(bad, std::ios::binary) << std::string(4096, '\x7f');
  GstElement* pipe = launch("filesrc location=" + clipPath() + " ! decodebin ! videoconvert ! dttgradient ! dttmatch model=" +
                            bad + " ! fakesink");
  EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  const std::string err = runToEos(pipe, 10);
  EXPECT_NE(err.find(bad), std::string::npos) << err;
  EXPECT_NE(err.find("Could not load model"), std::string::npos) << err;
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
}

TEST(Pipeline, ResolutionChangeMidStream) {
  const std::string json = scratchDir() + "/resize.jsonl";
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" +
                            rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width, kSize.height, kFps) +
                            "\" ! dttgradient ! dttmatch model=" + arrowModel() +
                            " ! dttnms mode=across-objects ! dttjson location=" + json + " ! fakesink sync=false");
  GstElement* src = byName(pipe, "src");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  const cv::Size big(640, 480);
  for (int i = 0; i < 6; ++i) {
    if (i == 3) {
      GstCaps* caps = gst_caps_from_string(rawCaps(GST_VIDEO_FORMAT_BGR, big.width, big.height, kFps).c_str());
      gst_app_src_set_caps(GST_APP_SRC(src), caps);
      gst_caps_unref(caps);
    }
    pushBgr(src, makeFrame(i < 3 ? kSize : big, {arrowAt(i) * (i < 3 ? 1 : 2)}, 500 + i), i);
  }
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  EXPECT_EQ(runToEos(pipe), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(pipe);
  const auto lines = readLines(json);
  ASSERT_EQ(lines.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(lines[i]["width"], i < 3 ? 320 : 640);
    ASSERT_EQ(lines[i]["objects"].size(), 1u) << lines[i].dump();
    const auto rec = dtt::recordFromJson(lines[i]["objects"][0]);
    EXPECT_GE(iou(rec.box, objectBox(0, arrowAt(i) * (i < 3 ? 1 : 2))), 0.8f) << lines[i].dump();
  }
}

// The tool and the bin share one set of defaults and one detection record: the same model on the
// same real frames gives the same detections, field for field, at the defaults and with every
// setting changed. The frames are lossless PNGs (sbm case5), so both read the same pixels.
static std::vector<nlohmann::json> jsonLines(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

TEST(Pipeline, DetectToolAndBinGiveTheSameDetections) {
  const std::string build = DTT_BUILD_ROOT, frames = dataDir() + "/sbm/case5/test";
  ASSERT_TRUE(g_file_test((frames + "/segseg_i0.png").c_str(), G_FILE_TEST_EXISTS)) << "missing real data in " << frames;
  const std::string model = scratchDir() + "/pin.dtt";
  const std::string train = build + "/tools/dtt-train/dtt-train --image " + std::string(DTT_SOURCE_ROOT) +
                            "/examples/data/pin/train.png --auto-mask --name pin --rotations 0:350:10 --output " +
                            model + " --overwrite 2>/dev/null";
  ASSERT_EQ(std::system(train.c_str()), 0) << train;
  constexpr int kFrames = 6;
  std::string images;
  for (int i = 0; i < kFrames; ++i) images += " " + frames + "/segseg_i" + std::to_string(i) + ".png";
  // The same model with DTT-OPT cascades and calibrated scores (negatives: opencv-doc's photos).
  const std::string opt_model = scratchDir() + "/pin-opt.dtt";
  const std::string upgrade = build + "/tools/dtt-train/dtt-train --upgrade " + model + " --output " + opt_model +
                              " --clusters 4 --cache " + scratchDir() + "/cache 2>/dev/null";
  ASSERT_EQ(std::system(upgrade.c_str()), 0) << upgrade;
  struct Setting {
    std::string model, tool_flags, bin_props;
  };
  const std::string rank_net = std::string(DTT_SOURCE_ROOT) + "/models/rank/lmo-rank.json";
  const Setting settings[] = {
      {model, "", ""},
      {model, "--threshold 70 --nms 0.2 --nms-mode across-objects --max-detections 3 --color-check 0.5",
       "threshold=70 iou-threshold=0.2 nms-mode=across-objects max-detections=3 color-check=0.5"},
      {opt_model, "", ""},
      {opt_model, "--method exhaustive --plain-scores", "method=exhaustive calibrated=false"},
      // Refinement (issue 11) and the overlap measures for rotated parts, contours carried.
      {model, "--refine full --nms-overlap mask", "refine=full nms-overlap=mask"},
      {model, "--refine fast --min-fit 0 --nms-overlap rbox --contour", "refine=fast min-fit=0 nms-overlap=rbox contour=true"},
      {opt_model, "--search first-match", "search=first-match"},
      // The ranking network in front (the pin is none of its objects: ranked after them, still found).
      {opt_model, "--search first-match --top-k 2 --rank " + rank_net, "search=first-match top-k=2 rank=" + rank_net},
      // The cap per object (bounds dttverify's crops).
      {model, "--threshold 60 --max-per-object 2", "threshold=60 max-per-object=2"},
      // A passing window's best member only (DTT-OPT at many templates).
      {opt_model, "--cascade-best 1", "cascade-best=1"}};
  std::vector<std::vector<nlohmann::json>> results;
  for (const Setting& s : settings) {
    SCOPED_TRACE((s.model == model ? "LINE-2D model, " : "DTT-OPT model, ") +
                 (s.tool_flags.empty() ? std::string("defaults") : s.tool_flags));
    const std::string tool_out = scratchDir() + "/tool.jsonl", bin_out = scratchDir() + "/bin.jsonl";
    const std::string detect = build + "/tools/dtt-detect/dtt-detect --model " + s.model + " " + s.tool_flags +
                               images + " > " + tool_out;
    ASSERT_EQ(std::system(detect.c_str()), 0) << detect;
    GstElement* pipe = launch("multifilesrc location=" + frames + "/segseg_i%d.png index=0 stop-index=" +
                              std::to_string(kFrames - 1) + " caps=image/png,framerate=1/1 ! pngdec ! videoconvert ! "
                              "video/x-raw,format=BGR ! dttdetect model=" + s.model + " " + s.bin_props +
                              " ! dttjson location=" + bin_out + " ! fakesink sync=false");
    ASSERT_NE(pipe, nullptr);
    gst_element_set_state(pipe, GST_STATE_PLAYING);
    EXPECT_EQ(runToEos(pipe), "");
    gst_element_set_state(pipe, GST_STATE_NULL);
    gst_object_unref(pipe);
    const auto tool = jsonLines(tool_out), bin = jsonLines(bin_out);
    ASSERT_EQ(tool.size(), static_cast<size_t>(kFrames));
    ASSERT_EQ(bin.size(), static_cast<size_t>(kFrames));
    size_t total = 0;
    for (int i = 0; i < kFrames; ++i) {
      EXPECT_EQ(tool[i]["detections"], bin[i]["objects"]) << "frame " << i;
      total += tool[i]["detections"].size();
    }
    EXPECT_GE(total, static_cast<size_t>(kFrames)) << "the pin is in every frame";
    results.push_back(tool);
  }
  // Exhaustive matching with plain scores ignores the new chunks: the LINE-2D model's detections.
  ASSERT_EQ(results.size(), 10u);
  // Refined detections say so, carry a fit, a rotated box and sub-pixel placements; contours when asked.
  for (int r : {4, 5})
    for (int i = 0; i < kFrames; ++i)
      for (const auto& d : results[r][i]["detections"]) {
        if (r == 4) {  // verified: refined, and most of the outline found
          EXPECT_EQ(d.value("refined", false), true) << "frame " << i;
          EXPECT_GE(d.value("fit", 0.0), 0.5) << "frame " << i;
        }
        EXPECT_EQ(d["rbox"].size(), 5u);
        EXPECT_EQ(d["placement"].size(), 2u);
        EXPECT_EQ(d.contains("contour"), r == 5);
      }
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(results[3][i]["detections"], results[0][i]["detections"]) << "frame " << i;
  // One object: first-match search is best-match search.
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(results[6][i]["detections"], results[2][i]["detections"]) << "frame " << i;
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(results[7][i]["detections"], results[2][i]["detections"]) << "frame " << i;
  size_t capped = 0;  // frames where the cap binds: the piles of pins hold more than two
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_LE(results[8][i]["detections"].size(), 2u) << "frame " << i;
    capped += results[8][i]["detections"].size() == 2u;
  }
  EXPECT_GE(capped, 1u);
}

