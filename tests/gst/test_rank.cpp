// dttrank: rankings per region or for the whole frame from the committed network, the same as
// the engine's; top-k and min-score; clear errors for bad settings; dttdetect rank=. dttverify:
// detections rescored by the same network.
#include "gst_test_util.hpp"

#include "dtt/gst/detections.hpp"
#include "dtt/gst/ranking_meta.h"
#include "dtt/nms.hpp"
#include "dtt/rank.hpp"
#include "dtt/verify.hpp"

#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <functional>
#include <tuple>

using namespace dtt::test;

namespace {

const std::string kNet = std::string(DTT_SOURCE_ROOT) + "/models/rank/lmo-rank.json";

struct GotRanking {
  bool whole = false;
  GstVideoRectangle rect{0, 0, 0, 0};
  std::vector<std::string> objects;
  std::vector<double> scores;
};

std::vector<GotRanking> rankingsOf(GstBuffer* buf) {
  std::vector<GotRanking> out;
  for (guint i = 0; i < dtt_buffer_get_ranking_count(buf); ++i) {
    GotRanking r;
    gboolean whole = FALSE;
    const guint n = dtt_buffer_get_ranking(buf, i, &r.rect, &whole, nullptr, nullptr, 0);
    std::vector<const gchar*> names(n);
    r.scores.resize(n);
    dtt_buffer_get_ranking(buf, i, &r.rect, &whole, names.data(), r.scores.data(), n);
    r.whole = whole;
    for (const gchar* s : names) r.objects.push_back(s);
    out.push_back(std::move(r));
  }
  return out;
}

// Pushes `frame`, given its metas by `add`, through "appsrc ! DESC ! appsink" and hands the buffer
// that comes out (none: a failed test) and the pipeline to `read`.
void pushThrough(const std::string& desc, const cv::Mat& frame, GstVideoFormat format,
                 const std::function<void(GstBuffer*)>& add, const std::function<void(GstBuffer*, GstElement*)>& read) {
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(format, frame.cols, frame.rows) +
                            "\" ! " + desc + " ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  EXPECT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  GstBuffer* buf = frameBuffer(frame, format);
  add(buf);
  GST_BUFFER_PTS(buf) = 0;
  EXPECT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), buf), GST_FLOW_OK);
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  if (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    read(gst_sample_get_buffer(s), pipe);
    gst_sample_unref(s);
  } else {
    ADD_FAILURE() << desc << ": no buffer came out";
  }
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement* e : {src, sink, pipe}) gst_object_unref(e);
}

// Pushes `frame` (with ROI metas at `rois`, of type `roi_type`) through "appsrc ! DESC ! appsink"
// and returns the rankings on the buffer that comes out.
std::vector<GotRanking> rankThrough(const std::string& desc, const cv::Mat& frame, const std::vector<cv::Rect>& rois,
                                    const char* roi_type = "box", GstVideoFormat format = GST_VIDEO_FORMAT_BGR) {
  std::vector<GotRanking> got;
  pushThrough(
      desc, frame, format,
      [&](GstBuffer* buf) {
        for (const cv::Rect& r : rois)
          gst_buffer_add_video_region_of_interest_meta(buf, roi_type, r.x, r.y, r.width, r.height);
      },
      [&](GstBuffer* out, GstElement*) { got = rankingsOf(out); });
  return got;
}

cv::Mat lmoFrame() {
  const cv::Mat img = cv::imread(dataDir() + "/lmo/test/000002/rgb/000017.png", cv::IMREAD_COLOR);
  EXPECT_FALSE(img.empty()) << "the LM-O frame under " << dataDir();
  return img;
}

// Starting a pipeline with this `element` (dttrank by default) setting fails with an error holding `says`.
void expectStartError(const std::string& settings, const std::string& says, const std::string& element = "dttrank") {
  GstElement* pipe = launch("videotestsrc num-buffers=2 ! video/x-raw,format=BGR,width=64,height=48 ! " + element +
                            " " + settings + " ! fakesink");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  const std::string err = runToEos(pipe, 30);
  EXPECT_NE(err.find(says), std::string::npos) << settings << " gave: " << err;
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
}

}  // namespace

TEST(Rank, WholeFrameRankingIsTheEnginesAndSumsToOne) {
  const cv::Mat img = lmoFrame();
  const std::vector<GotRanking> got = rankThrough("dttrank network=" + kNet, img, {});
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].whole);
  const dtt::Ranker ranker(kNet);
  const std::vector<dtt::ObjectScore> want = ranker.rank(img, cv::Rect2d());
  ASSERT_EQ(got[0].objects.size(), want.size());
  double sum = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[0].objects[i], want[i].object);
    EXPECT_NEAR(got[0].scores[i], want[i].score, 1e-6);
    if (i > 0) {
      EXPECT_LE(got[0].scores[i], got[0].scores[i - 1]) << "best first";
    }
    sum += got[0].scores[i];
  }
  EXPECT_NEAR(sum, 1.0, 1e-4);
}

TEST(Rank, OneRankingPerRegionOfInterestWithTopKAndMinScore) {
  const cv::Mat img = lmoFrame();
  // Two boxes in frame 17: any boxes do; the point is the regions.
  const std::vector<cv::Rect> rois = {{300, 180, 60, 70}, {100, 220, 90, 80}};
  const std::vector<GotRanking> got = rankThrough("dttrank top-k=3 network=" + kNet, img, rois);
  ASSERT_EQ(got.size(), 2u);
  const dtt::Ranker ranker(kNet);
  for (size_t i = 0; i < rois.size(); ++i) {
    EXPECT_FALSE(got[i].whole);
    EXPECT_EQ(got[i].rect.x, rois[i].x);
    EXPECT_EQ(got[i].rect.w, rois[i].width);
    ASSERT_EQ(got[i].objects.size(), 3u);
    const auto want = ranker.rank(img, cv::Rect2d(rois[i]));
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(got[i].objects[k], want[k].object);
      EXPECT_NEAR(got[i].scores[k], want[k].score, 1e-6);
    }
  }
  // min-score leaves out the objects below it; objects= restricts the softmax to those.
  for (const GotRanking& r : rankThrough("dttrank min-score=0.2 network=" + kNet, img, rois))
    for (double s : r.scores) EXPECT_GE(s, 0.2);
  for (const GotRanking& r : rankThrough("dttrank objects=duck,cat network=" + kNet, img, rois)) {
    ASSERT_EQ(r.objects.size(), 2u);
    EXPECT_NEAR(r.scores[0] + r.scores[1], 1.0, 1e-4);
  }
  // roi-type picks the regions; regions=frame ignores them; regions=roi without any ranks nothing.
  EXPECT_EQ(rankThrough("dttrank roi-type=other network=" + kNet, img, rois).size(), 1u) << "none fits: whole frame";
  EXPECT_EQ(rankThrough("dttrank roi-type=box network=" + kNet, img, rois).size(), 2u);
  const auto frame = rankThrough("dttrank regions=frame network=" + kNet, img, rois);
  ASSERT_EQ(frame.size(), 1u);
  EXPECT_TRUE(frame[0].whole);
  EXPECT_TRUE(rankThrough("dttrank regions=roi network=" + kNet, img, {}).empty());
  EXPECT_EQ(rankThrough("dttrank max-regions=1 network=" + kNet, img, rois).size(), 1u);
}

TEST(Rank, AnyFormatAndOddSizesAndRegionsOffTheFrame) {
  const cv::Mat img = lmoFrame();
  for (GstVideoFormat f : {GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_I420, GST_VIDEO_FORMAT_NV12,
                           GST_VIDEO_FORMAT_RGBx}) {
    const auto got = rankThrough("dttrank network=" + kNet, img, {}, "box", f);
    ASSERT_EQ(got.size(), 1u) << gst_video_format_to_string(f);
    EXPECT_EQ(got[0].objects.size(), 8u);
  }
  for (cv::Size s : {cv::Size(1, 1), cv::Size(7, 5), cv::Size(1, 300), cv::Size(333, 2)}) {
    cv::Mat small;
    cv::resize(img, small, s);
    EXPECT_EQ(rankThrough("dttrank network=" + kNet, small, {}).size(), 1u) << s;
  }
  // A region reaching over the border is clipped; one entirely off the frame is skipped.
  const auto got = rankThrough("dttrank regions=roi network=" + kNet, img, {{600, 440, 100, 100}, {900, 900, 10, 10}});
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].rect.w, 40);
}

TEST(Rank, BadSettingsFailTheStartWithAClearError) {
  expectStartError("", "No ranking network given");
  expectStartError("network=/nonexistent/rank.json", "/nonexistent/rank.json: cannot open");
  const std::string junk = scratchDir() + "/junk-rank.json";
  std::ofstream(junk) << "{\"format\": \"dtt-ranker\", \"version\": 1, ";
  expectStartError("network=" + junk, junk + ": not a JSON ranker descriptor");
  const std::string onnx = scratchDir() + "/junk-rank.onnx";
  std::ofstream(onnx) << std::string(3000, 'z');
  std::ifstream in(kNet);
  nlohmann::json j = nlohmann::json::parse(in);
  j["network"] = onnx;
  const std::string bad_net = scratchDir() + "/bad-net.json";
  std::ofstream(bad_net) << j.dump();
  expectStartError("network=" + bad_net, onnx);
  expectStartError("objects=duck,unicorn network=" + kNet, "no prototype for: unicorn");
}

// regions=proposals: the engine's regions are ranked, each on its own, and the maps they came
// from are left on the buffer for dttmatch, which then finds the object without building any.
TEST(Rank, ProposalsRankTheEnginesRegionsAndLeaveTheirMaps) {
  const std::string model = makeModel(scratchDir() + "/rank-proposals.dtt", {0});
  const cv::Mat frame = makeFrame({320, 240}, {{180, 100}}, 9);
  const cv::Rect arrow = objectBox(0, {180, 100});
  const std::string rank = "dttrank network=" + kNet + " regions=proposals proposals=3 model=" + model;
  const auto got = rankThrough(rank, frame, {});
  ASSERT_FALSE(got.empty());
  EXPECT_LE(got.size(), 3u);
  bool holds = false;
  for (const GotRanking& r : got) {
    EXPECT_FALSE(r.whole);
    EXPECT_EQ(r.objects.size(), 8u);
    holds |= dtt::inRegion(arrow, cv::Rect2d(r.rect.x, r.rect.y, r.rect.w, r.rect.h));
  }
  EXPECT_TRUE(holds);
  // Any format and odd sizes: a ranking each (the whole frame where nothing is proposed).
  for (GstVideoFormat f : {GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_I420, GST_VIDEO_FORMAT_NV12})
    EXPECT_FALSE(rankThrough(rank, frame, {}, "box", f).empty()) << gst_video_format_to_string(f);
  // With a colour check: colour frames use it; grey ones are proposed without it (a warning),
  // not stopped.
  for (GstVideoFormat f : {GST_VIDEO_FORMAT_BGR, GST_VIDEO_FORMAT_GRAY8})
    EXPECT_FALSE(rankThrough(rank + " proposal-color-check=0.5", frame, {}, "box", f).empty())
        << gst_video_format_to_string(f);
  for (cv::Size sz : {cv::Size(1, 1), cv::Size(7, 5), cv::Size(1, 300), cv::Size(333, 2)}) {
    cv::Mat small;
    cv::resize(frame, small, sz);
    EXPECT_EQ(rankThrough(rank, small, {}).size(), 1u) << sz;
  }
  // Upstream ROI metas are not what is ranked then.
  EXPECT_EQ(rankThrough(rank, frame, {{0, 0, 20, 20}}).size(), got.size());
  // A frame with nothing to propose: the whole frame is ranked.
  const auto flat = rankThrough(rank, cv::Mat(240, 320, CV_8UC3, cv::Scalar(90, 90, 90)), {});
  ASSERT_EQ(flat.size(), 1u);
  EXPECT_TRUE(flat[0].whole);
  // Downstream, dttmatch takes the attached maps.
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, 320, 240) + "\" ! " +
                            rank + " ! dttmatch name=m search=first-match model=" + model + " ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  GstElement* match = byName(pipe, "m");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  GstBuffer* buf = frameBuffer(frame, GST_VIDEO_FORMAT_BGR);
  GST_BUFFER_PTS(buf) = 0;
  ASSERT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), buf), GST_FLOW_OK);
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink));
  ASSERT_NE(s, nullptr);
  bool found = false;
  gpointer state = nullptr;
  while (GstMeta* meta = gst_buffer_iterate_meta_filtered(gst_sample_get_buffer(s), &state,
                                                          GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE)) {
    const auto* roi = reinterpret_cast<GstVideoRegionOfInterestMeta*>(meta);
    if (g_quark_to_string(roi->roi_type) == std::string("arrow"))
      found |= dtt::iou(arrow, cv::Rect(roi->x, roi->y, roi->w, roi->h)) > 0.5f;
  }
  gst_sample_unref(s);
  EXPECT_TRUE(found);
  guint64 own = 99, shared = 0;
  g_object_get(match, "pyramids-computed", &own, "pyramids-shared", &shared, nullptr);
  EXPECT_EQ(own, 0u);
  EXPECT_EQ(shared, 1u);
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement* e : {src, sink, match, pipe}) gst_object_unref(e);
  // Bad settings fail the start, naming what is wrong.
  expectStartError("regions=proposals network=" + kNet, "regions=proposals needs a model");
  expectStartError("regions=proposals model=/nonexistent/m.dtt network=" + kNet, "/nonexistent/m.dtt");
}

// dttoverlay draws the rankings: each region's box and best objects, or the whole frame's.
TEST(Rank, OverlayDrawsTheRankings) {
  const cv::Mat img = lmoFrame();
  for (const char* regions : {"frame", "roi"}) {
    GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, img.cols, img.rows) +
                              "\" ! dttrank regions=" + regions + " network=" + kNet +
                              " ! dttoverlay ! appsink name=sink sync=false");
    GstElement* src = byName(pipe, "src");
    GstElement* sink = byName(pipe, "sink");
    gst_element_set_state(pipe, GST_STATE_PLAYING);
    GstBuffer* buf = frameBuffer(img, GST_VIDEO_FORMAT_BGR);
    gst_buffer_add_video_region_of_interest_meta(buf, "box", 300, 180, 60, 70);
    GST_BUFFER_PTS(buf) = 0;
    ASSERT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), buf), GST_FLOW_OK);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
    GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink));
    ASSERT_NE(s, nullptr);
    GstVideoInfo info;
    gst_video_info_from_caps(&info, gst_sample_get_caps(s));
    const cv::Mat out = bufferToBgr(gst_sample_get_buffer(s), info);
    gst_sample_unref(s);
    // Whole frame: text at the top left; a region: its box edge and the text above it.
    const cv::Rect where = std::string(regions) == "frame" ? cv::Rect(0, 0, 200, 30) : cv::Rect(295, 160, 70, 100);
    EXPECT_GT(cv::norm(out(where), img(where), cv::NORM_L1), 1000.0) << regions;
    EXPECT_EQ(cv::norm(out(cv::Rect(500, 400, 100, 60)), img(cv::Rect(500, 400, 100, 60)), cv::NORM_INF), 0) << regions;
    gst_element_set_state(pipe, GST_STATE_NULL);
    for (GstElement* e : {src, sink, pipe}) gst_object_unref(e);
  }
}

// dttdetect rank=NET puts a dttrank in front: its rankings reach the buffer and first-match
// reads them; without rank= the bin passes frames through it untouched.
TEST(Rank, DttdetectRanksWhenGivenANetwork) {
  const std::string model = makeModel(scratchDir() + "/rank-arrow.dtt", {0});
  const cv::Mat frame = makeFrame({320, 240}, {{100, 80}}, 5);
  const auto with = rankThrough("dttdetect search=first-match top-k=2 rank=" + kNet + " model=" + model, frame, {});
  ASSERT_EQ(with.size(), 1u);
  EXPECT_EQ(with[0].objects.size(), 2u);
  EXPECT_TRUE(rankThrough("dttdetect model=" + model, frame, {}).empty());
  // rank-regions=proposals: the model's own templates propose the regions the network ranks.
  const auto proposed = rankThrough(
      "dttdetect search=first-match rank-regions=proposals proposals=2 rank=" + kNet + " model=" + model, frame, {});
  ASSERT_FALSE(proposed.empty());
  EXPECT_LE(proposed.size(), 2u);
  EXPECT_FALSE(proposed[0].whole);
  GstElement* d = gst_element_factory_make("dttdetect", nullptr);
  guint k = 0;
  g_object_set(d, "top-k", 4u, nullptr);
  g_object_get(d, "top-k", &k, nullptr);
  EXPECT_EQ(k, 4u);
  gst_object_unref(d);
}

namespace {

struct GotDetection {
  std::string object;
  double score = 0, confidence = 0;
  bool from_dtt = false;
};

// Pushes `frame` with dttmatch-like detections `dets` (object, box, score) and one ROI of another
// element through "appsrc ! DESC ! appsink"; returns the ROIs on the buffer that comes out.
void addDetection(GstBuffer* buf, const cv::Mat& frame, const std::string& object, cv::Rect box, double score) {
  DttDetection d{};
  d.object = object.c_str();
  d.object_id = -1;
  d.score = score;
  d.confidence = score / 100;
  d.x = box.x;
  d.y = box.y;
  d.width = box.width;
  d.height = box.height;
  d.scale = 1;
  dtt_buffer_add_detection(buf, &d, static_cast<guint>(frame.cols), static_cast<guint>(frame.rows));
}

std::vector<GotDetection> verifyThrough(const std::string& desc, const cv::Mat& frame,
                                        const std::vector<std::tuple<std::string, cv::Rect, double>>& dets) {
  std::vector<GotDetection> got;
  pushThrough(
      desc, frame, GST_VIDEO_FORMAT_BGR,
      [&](GstBuffer* buf) {
        for (const auto& [object, box, score] : dets) addDetection(buf, frame, object, box, score);
        gst_buffer_add_video_region_of_interest_meta(buf, "face", 10, 10, 50, 50);
      },
      [&](GstBuffer* out, GstElement*) {
        for (const DttDetection& d : dtt::gst::detections(out))
          got.push_back({d.object ? d.object : "", d.score, d.confidence, static_cast<bool>(d.from_dtt)});
      });
  return got;
}

}  // namespace

// dttverify: the engine's verified scores on the ROI metas, those under the threshold removed,
// unknown objects and other elements' ROIs left alone; weight 0 changes nothing; clear errors.
// With every committed network: the 96 px one and the two made for verification.
TEST(Verify, RescoresTheDetectionsAsTheEngineDoesAndDropsUnderTheThreshold) {
  for (const char* name : {"lmo-rank", "lmo-rank-fast", "lmo-rank-48"}) {
    SCOPED_TRACE(name);
    const std::string net = std::string(DTT_SOURCE_ROOT) + "/models/rank/" + name + ".json";
    const cv::Mat img = lmoFrame();
    const std::vector<std::tuple<std::string, cv::Rect, double>> dets = {
        {"duck", {300, 180, 60, 70}, 92}, {"cat", {100, 220, 90, 80}, 91}, {"pin", {400, 300, 50, 40}, 90}};
    const dtt::Ranker ranker(net);
    std::vector<std::string> objects;
    std::vector<cv::Rect2d> boxes;
    std::vector<float> scores;
    for (const auto& [o, b, s] : dets) {
      objects.push_back(o);
      boxes.emplace_back(b);
      scores.push_back(static_cast<float>(s));
    }
    const std::vector<float> want = dtt::verifiedScores(objects, boxes, scores, ranker, img);
    ASSERT_NE(want[0], want[1]);
    EXPECT_FLOAT_EQ(want[2], 90.f) << "pin has no prototype";

    const auto got = verifyThrough("dttverify threshold=0 network=" + net, img, dets);
    ASSERT_EQ(got.size(), 4u);
    for (size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(got[i].object, objects[i]);
      EXPECT_NEAR(got[i].score, want[i], 1e-3) << objects[i];
      EXPECT_NEAR(got[i].confidence, want[i] / 100, 1e-5) << objects[i];
      EXPECT_LE(got[i].score, scores[i] + 1e-3);
    }
    EXPECT_FALSE(got[3].from_dtt) << "the other element's ROI is kept as it was";

    // A threshold between the two verified scores removes the weaker one only.
    const double mid = 0.5 * (want[0] + want[1]);
    const auto kept = verifyThrough("dttverify threshold=" + std::to_string(mid) + " network=" + net, img, dets);
    ASSERT_EQ(kept.size(), 3u);
    const std::string gone = want[0] < want[1] ? "duck" : "cat";
    for (const GotDetection& d : kept) EXPECT_NE(d.object, gone);

    const auto same = verifyThrough("dttverify weight=0 network=" + net, img, dets);
    ASSERT_EQ(same.size(), 4u);
    for (size_t i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(same[i].score, scores[i]);
  }

  expectStartError("", "No ranking network given", "dttverify");
  expectStartError("network=/nonexistent/rank.json", "/nonexistent/rank.json: cannot open", "dttverify");
}

// Grey and I420 frames, and a box over the frame's border (its crop replicates the border): the
// detection is verified, and the counter says so.
TEST(Verify, AfterMatchingOnARealFrameInAnyFormat) {
  const cv::Mat img = lmoFrame();
  for (GstVideoFormat f : {GST_VIDEO_FORMAT_BGR, GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_I420}) {
    bool seen = false;
    pushThrough(
        "dttverify name=v threshold=0 network=" + kNet, img, f,
        [&](GstBuffer* buf) { addDetection(buf, img, "ape", {620, 460, 60, 60}, 90); },  // over the border
        [&](GstBuffer* out, GstElement* pipe) {
          const auto got = dtt::gst::detections(out);
          ASSERT_EQ(got.size(), 1u);
          EXPECT_LT(got[0].score, 90.0) << gst_video_format_to_string(f);
          GstElement* v = byName(pipe, "v");
          guint64 verified = 0;
          g_object_get(v, "verified", &verified, nullptr);
          gst_object_unref(v);
          EXPECT_EQ(verified, 1u);
          seen = true;
        });
    EXPECT_TRUE(seen) << gst_video_format_to_string(f);
  }
}
