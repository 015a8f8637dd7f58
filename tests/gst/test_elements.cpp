// GstHarness tests of each element: caps, metadata in and out, properties, bad values.
#include "gst_test_util.hpp"

#include "dtt/detection_json.hpp"
#include "dtt/gst/detections.hpp"
#include "dtt/matcher.hpp"
#include "dtt/draw.hpp"
#include "dtt/nms.hpp"
#include "dtt/refine.hpp"

#include <gst/check/gstharness.h>
#include <opencv2/imgproc.hpp>
#include <gtest/gtest.h>

#include <algorithm>

#include <fstream>
#include <map>

using namespace dtt::test;

namespace {

const cv::Size kSize(320, 240);
const cv::Point kAt(120, 90);

std::string modelPath() {
  static const std::string path = makeModel(scratchDir() + "/arrow.dtt");
  return path;
}

GType pyramidApi() { return g_type_from_name("DttPyramidMetaAPI"); }

GstElement* makeElement(const char* factory) {
  GstElement* e = gst_element_factory_make(factory, nullptr);
  EXPECT_NE(e, nullptr) << factory;
  return e;
}

GstHarness* harnessFor(GstElement* element, GstVideoFormat fmt, cv::Size size = kSize) {
  GstHarness* h = gst_harness_new_with_element(element, "sink", "src");
  gst_object_unref(element);  // the harness holds its own reference (transfer none)
  gst_harness_set_src_caps_str(h, rawCaps(fmt, size.width, size.height).c_str());
  return h;
}

// Pushes one frame with the arrow at `at` and pulls the result.
GstBuffer* pushFrame(GstHarness* h, GstVideoFormat fmt, cv::Point at = kAt, cv::Size size = kSize,
                     unsigned seed = 1) {
  GstBuffer* in = frameBuffer(makeFrame(size, {at}, seed), fmt);
  EXPECT_EQ(gst_harness_push(h, in), GST_FLOW_OK);
  return gst_harness_pull(h);
}

std::string messageOfError(GstElement* e) {
  GstBus* bus = gst_element_get_bus(e);
  std::string text;
  if (!bus) return text;
  while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError* err = nullptr;
    gchar* dbg = nullptr;
    gst_message_parse_error(m, &err, &dbg);
    text += std::string(err->message) + " " + (dbg ? dbg : "");
    g_error_free(err);
    g_free(dbg);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  return text;
}

const GstVideoFormat kAnalysisFormats[] = {GST_VIDEO_FORMAT_GRAY8, GST_VIDEO_FORMAT_BGR,  GST_VIDEO_FORMAT_BGRx,
                                           GST_VIDEO_FORMAT_RGB,   GST_VIDEO_FORMAT_RGBx, GST_VIDEO_FORMAT_I420,
                                           GST_VIDEO_FORMAT_NV12};

}  // namespace

TEST(Plugin, ListsEveryElementWithDocsAndDashedProperties) {
  for (const char* name : {"dttgradient", "dttmatch", "dttnms", "dttoverlay", "dttjson", "dttdetect", "dttpublish"}) {
    GstElementFactory* f = gst_element_factory_find(name);
    ASSERT_NE(f, nullptr) << name;
    const char* desc = gst_element_factory_get_metadata(f, GST_ELEMENT_METADATA_DESCRIPTION);
    EXPECT_NE(std::string(desc).find("gst-launch-1.0"), std::string::npos) << name << ": no example launch line";
    EXPECT_EQ(gst_element_factory_get_num_pad_templates(f), 2u) << name;
    GstElement* e = gst_element_factory_create(f, nullptr);
    guint n = 0;
    GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
    for (guint i = 0; i < n; ++i) {
      EXPECT_EQ(std::string(specs[i]->name).find('_'), std::string::npos) << name << "." << specs[i]->name;
      EXPECT_TRUE(g_param_spec_get_blurb(specs[i]) && *g_param_spec_get_blurb(specs[i])) << specs[i]->name;
    }
    g_free(specs);
    gst_object_unref(e);
    gst_object_unref(f);
  }
}

TEST(Gradient, AttachesPyramidForEveryFormat) {
  for (GstVideoFormat fmt : kAnalysisFormats) {
    GstHarness* h = harnessFor(makeElement("dttgradient"), fmt);
    GstBuffer* out = pushFrame(h, fmt);
    ASSERT_NE(out, nullptr) << gst_video_format_to_string(fmt);
    EXPECT_NE(gst_buffer_get_meta(out, pyramidApi()), nullptr) << gst_video_format_to_string(fmt);
    guint64 computed = 0;
    g_object_get(h->element, "pyramids-computed", &computed, nullptr);
    EXPECT_EQ(computed, 1u);
    gst_buffer_unref(out);
    gst_harness_teardown(h);
  }
}

TEST(Gradient, RefusesUnsupportedCaps) {
  GstHarness* h = gst_harness_new("dttgradient");
  gst_harness_set_src_caps_str(h, "video/x-raw,format=YUY2,width=320,height=240,framerate=30/1");
  GstBuffer* in = gst_buffer_new_allocate(nullptr, 320 * 240 * 2, nullptr);
  EXPECT_EQ(gst_harness_push(h, in), GST_FLOW_NOT_NEGOTIATED);
  gst_harness_teardown(h);
  GstElement* e = makeElement("dttgradient");
  GstPad* sink = gst_element_get_static_pad(e, "sink");
  GstCaps* audio = gst_caps_from_string("audio/x-raw,format=S16LE,rate=44100,channels=1");
  EXPECT_FALSE(gst_pad_query_accept_caps(sink, audio));
  gst_caps_unref(audio);
  gst_object_unref(sink);
  gst_object_unref(e);
}

TEST(Gradient, PropertiesAndBadValues) {
  GstElement* e = makeElement("dttgradient");
  g_object_set(e, "spreading", "5,10", "vote-min", 3, "blur", 7, "weak-threshold", 20.0f, nullptr);
  gchar* s = nullptr;
  gint vote = 0, blur = 0;
  g_object_get(e, "spreading", &s, "vote-min", &vote, "blur", &blur, nullptr);
  EXPECT_STREQ(s, "5,10");
  g_free(s);
  EXPECT_EQ(vote, 3);
  EXPECT_EQ(blur, 7);
  for (const char* bad : {"", "4,x", "4,,8", "0,8", "4,8,8,8,8", "17"}) {
    g_object_set(e, "spreading", bad, nullptr);
    g_object_get(e, "spreading", &s, nullptr);
    EXPECT_STREQ(s, "5,10") << "accepted " << bad;
    g_free(s);
  }
  gst_object_unref(e);
}

TEST(Gradient, DebugViewReplacesPicture) {
  GstElement* e = makeElement("dttgradient");
  g_object_set(e, "debug-view", TRUE, nullptr);
  GstHarness* h = harnessFor(e, GST_VIDEO_FORMAT_BGR);
  const cv::Mat frame = makeFrame(kSize, {kAt}, 1);
  GstVideoInfo info;
  gst_harness_push(h, frameBuffer(frame, GST_VIDEO_FORMAT_BGR, &info));
  GstBuffer* out = gst_harness_pull(h);
  const cv::Mat view = bufferToBgr(out, info);
  // Flat background has no orientation (black); the object's outline is coloured.
  EXPECT_EQ(view.at<cv::Vec3b>(5, 5), cv::Vec3b(0, 0, 0));
  const cv::Rect box = objectBox(0, kAt);
  EXPECT_GT(cv::countNonZero(cv::Mat(view(box).reshape(1)) > 0), box.area() / 10);
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(Gradient, MetaKeptOnCopyDroppedOnScale) {
  GstHarness* h = harnessFor(makeElement("dttgradient"), GST_VIDEO_FORMAT_GRAY8);
  GstBuffer* out = pushFrame(h, GST_VIDEO_FORMAT_GRAY8);
  GstBuffer* copy = gst_buffer_copy(out);
  EXPECT_NE(gst_buffer_get_meta(copy, pyramidApi()), nullptr);
  GstMeta* meta = gst_buffer_get_meta(out, pyramidApi());
  GstBuffer* scaled = gst_buffer_new();
  GstVideoInfo in_info, out_info;
  gst_video_info_set_format(&in_info, GST_VIDEO_FORMAT_GRAY8, 320, 240);
  gst_video_info_set_format(&out_info, GST_VIDEO_FORMAT_GRAY8, 160, 120);
  GstVideoMetaTransform scale = {&in_info, &out_info};
  meta->info->transform_func(scaled, meta, out, gst_video_meta_transform_scale_get_quark(), &scale);
  EXPECT_EQ(gst_buffer_get_meta(scaled, pyramidApi()), nullptr);
  gst_buffer_unref(scaled);
  gst_buffer_unref(copy);
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(Match, DetectsInEveryFormatWithRoiMeta) {
  for (GstVideoFormat fmt : kAnalysisFormats) {
    GstElement* e = makeElement("dttmatch");
    g_object_set(e, "model", modelPath().c_str(), nullptr);
    GstHarness* h = harnessFor(e, fmt);
    GstBuffer* out = pushFrame(h, fmt);
    ASSERT_NE(out, nullptr);
    const auto dets = dtt::gst::dttDetections(out);
    ASSERT_FALSE(dets.empty()) << gst_video_format_to_string(fmt);
    // The best detection is the arrow where it was pasted.
    const DttDetection* best = &dets[0];
    for (const auto& d : dets)
      if (d.score > best->score) best = &d;
    EXPECT_STREQ(best->object, "arrow");
    EXPECT_GT(iou(cv::Rect2d(best->x, best->y, best->width, best->height), objectBox(0, kAt)), 0.7f)
        << gst_video_format_to_string(fmt);
    GstVideoRegionOfInterestMeta* roi = best->meta;
    EXPECT_STREQ(g_quark_to_string(roi->roi_type), "arrow");
    GstStructure* det = gst_video_region_of_interest_meta_get_param(roi, "detection");
    ASSERT_NE(det, nullptr);
    double conf = -1, xmin = -1, xmax = -1;
    gint label_id = -1;
    EXPECT_STREQ(gst_structure_get_string(det, "label"), "arrow");
    EXPECT_TRUE(gst_structure_get_int(det, "label_id", &label_id));
    EXPECT_EQ(label_id, 0);
    EXPECT_TRUE(gst_structure_get_double(det, "confidence", &conf));
    EXPECT_TRUE(gst_structure_get_double(det, "x_min", &xmin));
    EXPECT_TRUE(gst_structure_get_double(det, "x_max", &xmax));
    EXPECT_NEAR(conf, best->score / 100.0, 1e-9);
    EXPECT_GT(conf, 0.8);
    EXPECT_LE(conf, 1.0);
    EXPECT_NEAR(xmin, roi->x / 320.0, 1e-9);
    EXPECT_NEAR(xmax, (roi->x + roi->w) / 320.0, 1e-9);
    EXPECT_GE(best->template_id, 0);
    EXPECT_FALSE(best->has_pose);  // trained from an image: no 6D pose
    gst_buffer_unref(out);
    gst_harness_teardown(h);
  }
}

TEST(Match, SameDetectionsAsTheEngine) {
  const cv::Mat frame = makeFrame(kSize, {kAt, {20, 20}}, 7);
  auto model = std::make_shared<const dtt::Model>(dtt::loadModel(modelPath()));
  dtt::MatchOptions opt;
  opt.threshold = 75;
  const auto expected = dtt::Matcher(model).detect(frame, opt);
  GstElement* e = makeElement("dttmatch");
  g_object_set(e, "model", modelPath().c_str(), "threshold", 75.0f, nullptr);
  GstHarness* h = harnessFor(e, GST_VIDEO_FORMAT_BGR);
  gst_harness_push(h, frameBuffer(frame, GST_VIDEO_FORMAT_BGR));
  GstBuffer* out = gst_harness_pull(h);
  const auto dets = dtt::gst::dttDetections(out);
  ASSERT_EQ(dets.size(), expected.size());
  ASSERT_GE(expected.size(), 2u);
  for (size_t i = 0; i < dets.size(); ++i) {
    EXPECT_EQ(dtt::toJson(dtt::gst::toRecord(dets[i])), dtt::detectionToJson(*model, expected[i])) << i;
    EXPECT_EQ(dets[i].origin_x, expected[i].x);
    EXPECT_EQ(dets[i].origin_y, expected[i].y);
  }
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

// Two arrows, one in the learnt red and one recoloured blue: with color-check only the red one is
// found, in every format with colour and at odd sizes too (I420/NV12 of odd width or height used
// to lose their colour silently); GRAY8 has none, so it warns and matches without the check.
TEST(Match, ColorCheckKeepsTheLearntColoursInEveryColourFormat) {
  const cv::Point other(20, 20);
  auto near = [](const DttDetection& d, cv::Point at) {
    return iou(cv::Rect2d(d.x, d.y, d.width, d.height), objectBox(0, at)) > 0.3f;
  };
  for (const cv::Size size : {kSize, cv::Size(kSize.width + 1, kSize.height + 1), cv::Size(kSize.width + 1, kSize.height)}) {
    cv::Mat frame = makeFrame(size, {kAt, other}, 5);
    cv::Mat part = frame(objectBox(0, other));
    for (int y = 0; y < part.rows; ++y)
      for (int x = 0; x < part.cols; ++x) {
        cv::Vec3b& p = part.at<cv::Vec3b>(y, x);
        if (p[2] > 150 && p[0] < 100) p = cv::Vec3b(200, 60, 20);  // the arrow's red turned blue
      }
    for (GstVideoFormat fmt : kAnalysisFormats) {
      SCOPED_TRACE(std::string(gst_video_format_to_string(fmt)) + " " + std::to_string(size.width) + "x" +
                   std::to_string(size.height));
      for (float check : {0.0f, 0.7f}) {
        GstElement* e = makeElement("dttmatch");
        g_object_set(e, "model", modelPath().c_str(), "color-check", check, nullptr);
        GstHarness* h = harnessFor(e, fmt, size);
        GstBus* bus = gst_bus_new();
        gst_element_set_bus(h->element, bus);
        ASSERT_EQ(gst_harness_push(h, frameBuffer(frame, fmt)), GST_FLOW_OK);
        GstBuffer* out = gst_harness_pull(h);
        ASSERT_NE(out, nullptr);
        const auto dets = dtt::gst::dttDetections(out);
        int at_red = 0, at_blue = 0;
        for (const auto& d : dets) {
          at_red += near(d, kAt);
          at_blue += near(d, other);
        }
        EXPECT_GT(at_red, 0) << "check " << check;
        const bool colour = fmt != GST_VIDEO_FORMAT_GRAY8;
        if (check > 0 && colour) EXPECT_EQ(at_blue, 0) << "the blue arrow passed the colour check";
        else EXPECT_GT(at_blue, 0) << "the shape alone should match the blue arrow, check " << check;
        GstMessage* w = gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING);
        EXPECT_EQ(w != nullptr, check > 0 && !colour) << "a warning exactly when the frames have no colour";
        if (w) gst_message_unref(w);
        gst_bus_set_flushing(bus, TRUE);  // messages left on it hold the element, which holds the bus
        gst_object_unref(bus);
        gst_buffer_unref(out);
        gst_harness_teardown(h);
      }
    }
  }
}

TEST(Match, UsesGradientMetaOnlyWhenParamsFit) {
  for (const char* spreading : {"4,8", "5,8"}) {
    GstHarness* h = gst_harness_new_parse(
        ("dttgradient spreading=" + std::string(spreading) + " ! dttmatch name=m model=" + modelPath()).c_str());
    gst_harness_set_src_caps_str(h, rawCaps(GST_VIDEO_FORMAT_GRAY8, 320, 240).c_str());
    for (int i = 0; i < 3; ++i) gst_buffer_unref(pushFrame(h, GST_VIDEO_FORMAT_GRAY8));
    GstElement* m = gst_bin_get_by_name(GST_BIN(h->element), "m");
    guint64 own = 0, shared = 0;
    g_object_get(m, "pyramids-computed", &own, "pyramids-shared", &shared, nullptr);
    const bool fits = std::string(spreading) == "4,8";
    EXPECT_EQ(own, fits ? 0u : 3u) << spreading;
    EXPECT_EQ(shared, fits ? 3u : 0u) << spreading;
    gst_object_unref(m);
    gst_harness_teardown(h);
  }
}

TEST(Match, MissingOrCorruptModelFailsAtStateChange) {
  const std::string corrupt = scratchDir() + "/corrupt.dtt";
  {
    std::ofstream f(corrupt, std::ios::binary);
    f << "this is not a model";
  }
  const std::string truncated = scratchDir() + "/truncated.dtt";
  {
    std::ifstream in(modelPath(), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  for (const std::string& path : {scratchDir() + "/missing.dtt", corrupt, truncated}) {
    GstElement* pipe = gst_pipeline_new(nullptr);
    GstElement* e = makeElement("dttmatch");
    gst_bin_add(GST_BIN(pipe), e);
    g_object_set(e, "model", path.c_str(), nullptr);
    EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE) << path;
    const std::string err = messageOfError(pipe);
    EXPECT_NE(err.find(path), std::string::npos) << err;
    gst_element_set_state(pipe, GST_STATE_NULL);
    gst_object_unref(pipe);
  }
  // No model at all, and an object the model does not have.
  GstElement* pipe = gst_pipeline_new(nullptr);
  GstElement* e = makeElement("dttmatch");
  gst_bin_add(GST_BIN(pipe), e);
  EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  EXPECT_NE(messageOfError(pipe).find("model"), std::string::npos);
  gst_element_set_state(pipe, GST_STATE_NULL);
  g_object_set(e, "model", modelPath().c_str(), "objects", "arrow,unicorn", nullptr);
  EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  EXPECT_NE(messageOfError(pipe).find("unicorn"), std::string::npos);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
}

TEST(Match, IntervalThresholdAndObjectsWhilePlaying) {
  GstElement* e = makeElement("dttmatch");
  g_object_set(e, "model", modelPath().c_str(), "interval", 2u, nullptr);
  GstHarness* h = harnessFor(e, GST_VIDEO_FORMAT_GRAY8);
  for (int i = 0; i < 4; ++i) {
    GstBuffer* out = pushFrame(h, GST_VIDEO_FORMAT_GRAY8);
    EXPECT_EQ(dtt::gst::dttDetections(out).empty(), i % 2 == 1) << "frame " << i;
    gst_buffer_unref(out);
  }
  g_object_set(e, "interval", 1u, "threshold", 100.0f, nullptr);
  GstBuffer* out = pushFrame(h, GST_VIDEO_FORMAT_GRAY8, kAt + cv::Point(3, 1));
  for (const auto& d : dtt::gst::dttDetections(out)) EXPECT_GE(d.score, 100.0);
  gst_buffer_unref(out);
  g_object_set(e, "threshold", 70.0f, "max-detections", 1, nullptr);
  out = pushFrame(h, GST_VIDEO_FORMAT_GRAY8);
  EXPECT_EQ(dtt::gst::dttDetections(out).size(), 1u);
  gst_buffer_unref(out);
  // An unknown object while playing is refused with a warning and the old setting stays.
  g_object_set(e, "objects", "unicorn", nullptr);
  gchar* objects = nullptr;
  g_object_get(e, "objects", &objects, nullptr);
  EXPECT_STREQ(objects, "");
  g_free(objects);
  gst_harness_teardown(h);
}

// dttmatch linked straight to dttnms hands its raw matches over in one meta; with anything in
// between they travel as ROI metas. Both give the same detections, and no raw meta leaks out.
TEST(Nms, RawMatchHandoffGivesTheDetectionsOfTheRoiPath) {
  const cv::Mat frame = makeFrame(kSize, {kAt, {200, 120}}, 11);
  std::vector<std::string> results[2];
  for (int via_identity = 0; via_identity < 2; ++via_identity) {
    GstHarness* h = gst_harness_new_parse(("dttmatch model=" + modelPath() + " threshold=45 " +
                                           (via_identity ? "! identity " : "") + "! dttnms iou-threshold=0.3")
                                              .c_str());
    gst_harness_set_src_caps_str(h, rawCaps(GST_VIDEO_FORMAT_BGR, 320, 240).c_str());
    gst_harness_push(h, frameBuffer(frame, GST_VIDEO_FORMAT_BGR));
    GstBuffer* out = gst_harness_pull(h);
    for (const auto& d : dtt::gst::dttDetections(out)) results[via_identity].push_back(dtt::toJson(dtt::gst::toRecord(d)).dump());
    gpointer state = nullptr;
    int other = 0;  // metas besides the ROIs and the pyramid: none (the raw meta is consumed)
    while (GstMeta* m = gst_buffer_iterate_meta(out, &state))
      other += m->info->api != GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE &&
               !g_str_has_prefix(g_type_name(m->info->api), "DttPyramid");
    EXPECT_EQ(other, 0);
    gst_buffer_unref(out);
    gst_harness_teardown(h);
    std::sort(results[via_identity].begin(), results[via_identity].end());
  }
  ASSERT_GE(results[0].size(), 2u) << "both arrows";
  EXPECT_EQ(results[0], results[1]);
}

// Every ROI that dttmatch attaches has its own id within the buffer, so that
// gst_buffer_get_video_region_of_interest_meta_id() finds each detection (not only the first);
// dttnms keeps the ids of what it keeps, the same on both of its paths.
TEST(Nms, RoiIdsAreUniqueLookedUpByIdAndKeptThroughNms) {
  const cv::Mat frame = makeFrame(kSize, {kAt, {200, 120}}, 11);
  // id -> record, for: dttmatch alone, then dttnms after a raw handoff and after ROI metas.
  std::map<gint, std::string> by_id[3];
  const char* tails[3] = {"", "! dttnms iou-threshold=0.3", "! identity ! dttnms iou-threshold=0.3"};
  for (int run = 0; run < 3; ++run) {
    GstHarness* h = gst_harness_new_parse(("dttmatch model=" + modelPath() + " threshold=45 " + tails[run]).c_str());
    gst_harness_set_src_caps_str(h, rawCaps(GST_VIDEO_FORMAT_BGR, 320, 240).c_str());
    gst_harness_push(h, frameBuffer(frame, GST_VIDEO_FORMAT_BGR));
    GstBuffer* out = gst_harness_pull(h);
    const std::vector<DttDetection> dets = dtt::gst::dttDetections(out);
    for (const DttDetection& d : dets) {
      EXPECT_GE(d.id, 1);
      EXPECT_TRUE(by_id[run].emplace(d.id, dtt::toJson(dtt::gst::toRecord(d)).dump()).second) << "id " << d.id << " twice";
      GstVideoRegionOfInterestMeta* found = gst_buffer_get_video_region_of_interest_meta_id(out, d.id);
      ASSERT_NE(found, nullptr) << "id " << d.id;
      EXPECT_EQ(found, d.meta);
    }
    if (run == 0) {
      ASSERT_GE(dets.size(), 3u) << "overlapping matches for NMS to remove";
      EXPECT_EQ(by_id[0].begin()->first, 1);
      EXPECT_EQ(by_id[0].rbegin()->first, static_cast<gint>(dets.size())) << "ids 1..n";
    }
    gst_buffer_unref(out);
    gst_harness_teardown(h);
  }
  ASSERT_GE(by_id[1].size(), 2u);
  ASSERT_LT(by_id[1].size(), by_id[0].size());
  EXPECT_EQ(by_id[1], by_id[2]) << "same ids for the same detections on both dttnms paths";
  for (const auto& [id, record] : by_id[1]) {
    ASSERT_TRUE(by_id[0].count(id)) << "id " << id << " was not dttmatch's";
    EXPECT_EQ(by_id[0][id], record) << "id " << id << " names another detection than before NMS";
  }
}

// ROIs already on the buffer (from another element) keep theirs; ours come after the largest.
TEST(Meta, RoiIdsFollowTheBuffersOtherRois) {
  GstBuffer* buf = gst_buffer_new();
  GstVideoRegionOfInterestMeta* other = gst_buffer_add_video_region_of_interest_meta(buf, "face", 1, 2, 3, 4);
  other->id = 7;
  DttDetection d{};
  d.object = "part";
  d.width = d.height = 10;
  d.id = 3;  // ignored
  GstVideoRegionOfInterestMeta* a = dtt_buffer_add_detection(buf, &d, 100, 100);
  GstVideoRegionOfInterestMeta* b = dtt_buffer_add_detection(buf, &d, 100, 100);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(other->id, 7);
  EXPECT_EQ(a->id, 8);
  EXPECT_EQ(b->id, 9);
  EXPECT_EQ(gst_buffer_get_video_region_of_interest_meta_id(buf, 9), b);
  EXPECT_EQ(dtt_buffer_next_roi_id(buf), 10);
  gst_buffer_unref(buf);
}

TEST(Nms, RemovesSuppressedMetasPerMode) {
  auto detection = [](const char* obj, int id, int x, double score) {
    DttDetection d{};
    d.object = obj;
    d.object_id = id;
    d.x = x;
    d.y = 50;
    d.width = 60;
    d.height = 40;
    d.score = score;
    d.scale = 1;
    d.from_dtt = TRUE;
    return d;
  };
  struct Case {
    const char* mode;
    size_t kept;
  };
  for (const Case& c : {Case{"per-object", 3}, Case{"across-objects", 2}, Case{"largest-wins", 2}}) {
    GstElement* e = makeElement("dttnms");
    gst_util_set_object_arg(G_OBJECT(e), "mode", c.mode);
    g_object_set(e, "iou-threshold", 0.5f, nullptr);
    GstHarness* h = harnessFor(e, GST_VIDEO_FORMAT_GRAY8);
    GstBuffer* in = frameBuffer(makeFrame(kSize, {}, 1), GST_VIDEO_FORMAT_GRAY8);
    const DttDetection a = detection("arrow", 0, 100, 90), b = detection("arrow", 0, 104, 85),
                       c2 = detection("cross", 1, 102, 80), far = detection("arrow", 0, 220, 70);
    for (const DttDetection* d : {&a, &b, &c2, &far}) dtt_buffer_add_detection(in, d, 320, 240);
    gst_buffer_add_video_region_of_interest_meta(in, "foreign", 100, 50, 60, 40);  // not ours: left alone
    gst_harness_push(h, in);
    GstBuffer* out = gst_harness_pull(h);
    const auto kept = dtt::gst::dttDetections(out);
    EXPECT_EQ(kept.size(), c.kept) << c.mode;
    EXPECT_EQ(dtt::gst::detections(out).size(), c.kept + 1) << c.mode;
    bool has_best = false, has_far = false;
    for (const auto& d : kept) {
      has_best |= d.score == 90 || (std::string(c.mode) == "largest-wins");
      has_far |= d.x == 220;
    }
    EXPECT_TRUE(has_best && has_far) << c.mode;
    gst_buffer_unref(out);
    gst_harness_teardown(h);
  }
}

TEST(Overlay, DrawsOnEveryFormatRespectingStrides) {
  const GstVideoFormat formats[] = {GST_VIDEO_FORMAT_BGR, GST_VIDEO_FORMAT_BGRx, GST_VIDEO_FORMAT_RGB,
                                    GST_VIDEO_FORMAT_RGBx, GST_VIDEO_FORMAT_I420, GST_VIDEO_FORMAT_NV12};
  for (GstVideoFormat fmt : formats) {
    // 318 wide: packed RGB rows are padded to a multiple of 4, so the stride differs from the width.
    const cv::Size size(fmt == GST_VIDEO_FORMAT_I420 || fmt == GST_VIDEO_FORMAT_NV12 ? 316 : 318, 240);
    GstHarness* h = harnessFor(makeElement("dttoverlay"), fmt, size);
    const cv::Mat frame(size, CV_8UC3, cv::Scalar(128, 128, 128));
    GstVideoInfo info;
    GstBuffer* in = frameBuffer(frame, fmt, &info);
    DttDetection d{};
    d.object = "arrow";
    d.x = 100;
    d.y = 60;
    d.width = 80;
    d.height = 50;
    d.score = 90;
    d.from_dtt = TRUE;
    dtt_buffer_add_detection(in, &d, size.width, size.height);
    gst_harness_push(h, in);
    GstBuffer* out = gst_harness_pull(h);
    const cv::Mat drawn = bufferToBgr(out, info);
    // Box edge is green (BGR 0,255,0), the inside and far away stay grey.
    const cv::Vec3b edge = drawn.at<cv::Vec3b>(85, 100), inside = drawn.at<cv::Vec3b>(85, 140),
                    corner = drawn.at<cv::Vec3b>(230, 5);
    EXPECT_GT(edge[1], 180) << gst_video_format_to_string(fmt);
    EXPECT_LT(edge[2], 90) << gst_video_format_to_string(fmt);
    EXPECT_NEAR(inside[1], 128, 12) << gst_video_format_to_string(fmt);
    EXPECT_NEAR(corner[0], 128, 12) << gst_video_format_to_string(fmt);
    gst_buffer_unref(out);
    gst_harness_teardown(h);
  }
  GstHarness* h = gst_harness_new("dttoverlay");
  gst_harness_set_src_caps_str(h, rawCaps(GST_VIDEO_FORMAT_GRAY8, 320, 240).c_str());
  EXPECT_EQ(gst_harness_push(h, gst_buffer_new_allocate(nullptr, 320 * 240, nullptr)), GST_FLOW_NOT_NEGOTIATED);
  gst_harness_teardown(h);
}

TEST(Overlay, DrawsTemplateFeaturesWithModel) {
  GstHarness* h = gst_harness_new_parse(
      ("dttmatch model=" + modelPath() + " ! dttoverlay draw-labels=false draw-features=true model=" + modelPath())
          .c_str());
  gst_harness_set_src_caps_str(h, rawCaps(GST_VIDEO_FORMAT_BGR, 320, 240).c_str());
  const cv::Mat frame = makeFrame(kSize, {kAt}, 3);
  GstVideoInfo info;
  gst_harness_push(h, frameBuffer(frame, GST_VIDEO_FORMAT_BGR, &info));
  GstBuffer* out = gst_harness_pull(h);
  const cv::Mat drawn = bufferToBgr(out, info);
  cv::Mat diff;
  cv::absdiff(drawn, frame, diff);
  cv::Mat inner = diff(objectBox(0, kAt) - cv::Point(-4, -4) + cv::Size(-8, -8)).reshape(1);
  EXPECT_GT(cv::countNonZero(inner > 40), 50);  // feature dots inside the box
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(Json, OneLinePerFrameWithEngineFieldsAndMessages) {
  const std::string out_path = scratchDir() + "/elements.jsonl";
  GstHarness* h = gst_harness_new_parse(("dttmatch model=" + modelPath() + " ! dttnms ! dttjson name=j location=" +
                                         out_path + " post-messages=true").c_str());
  GstElement* j = gst_bin_get_by_name(GST_BIN(h->element), "j");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_src_caps_str(h, rawCaps(GST_VIDEO_FORMAT_BGR, 320, 240).c_str());
  for (int i = 0; i < 3; ++i) {
    GstBuffer* in = frameBuffer(makeFrame(kSize, {kAt + cv::Point(10 * i, 0)}, 10 + i), GST_VIDEO_FORMAT_BGR);
    GST_BUFFER_PTS(in) = i * GST_SECOND / 30;
    gst_harness_push(h, in);
    gst_buffer_unref(gst_harness_pull(h));
  }
  gst_harness_teardown(h);  // stops: closes the file
  std::ifstream f(out_path);
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    const auto js = nlohmann::json::parse(line);
    EXPECT_EQ(js["frame"], n);
    EXPECT_EQ(js["pts"].get<uint64_t>(), n * GST_SECOND / 30);
    EXPECT_EQ(js["width"], 320);
    EXPECT_EQ(js["height"], 240);
    ASSERT_GE(js["objects"].size(), 1u);
    const auto rec = dtt::recordFromJson(js["objects"][0]);
    EXPECT_EQ(rec.object, "arrow");
    EXPECT_GT(iou(rec.box, objectBox(0, kAt + cv::Point(10 * n, 0))), 0.7f) << line;
    ++n;
  }
  EXPECT_EQ(n, 3);
  int messages = 0;
  while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ELEMENT)) {
    const GstStructure* s = gst_message_get_structure(m);
    if (gst_structure_has_name(s, "dtt-detections")) {
      guint64 ts = 0, rt = 0;
      EXPECT_TRUE(gst_structure_get_uint64(s, "timestamp", &ts));
      EXPECT_TRUE(gst_structure_get_uint64(s, "running-time", &rt));
      EXPECT_TRUE(gst_structure_has_field(s, "stream-time"));
      EXPECT_EQ(ts, messages * GST_SECOND / 30);
      const GValue* objs = gst_structure_get_value(s, "objects");
      ASSERT_TRUE(GST_VALUE_HOLDS_LIST(objs));
      ASSERT_GE(gst_value_list_get_size(objs), 1u);
      // The objects are the JSON records as structures: same field names, the box as an array.
      const GstStructure* o = gst_value_get_structure(gst_value_list_get_value(objs, 0));
      EXPECT_STREQ(gst_structure_get_string(o, "object"), "arrow");
      gint tid = -1;
      EXPECT_TRUE(gst_structure_get_int(o, "template_id", &tid));
      EXPECT_GE(tid, 0);
      const GValue* box = gst_structure_get_value(o, "box");
      ASSERT_TRUE(box && GST_VALUE_HOLDS_ARRAY(box));
      EXPECT_EQ(gst_value_array_get_size(box), 4u);
      const gchar* json = gst_structure_get_string(s, "json");
      ASSERT_NE(json, nullptr);
      EXPECT_EQ(nlohmann::json::parse(json)["objects"][0]["template_id"], tid);
      ++messages;
    }
    gst_message_unref(m);
  }
  EXPECT_EQ(messages, 3);
  gst_object_unref(bus);
  gst_object_unref(j);
}

TEST(Json, UnwritableLocationFailsAtStart) {
  GstElement* pipe = gst_pipeline_new(nullptr);
  GstElement* e = makeElement("dttjson");
  gst_bin_add(GST_BIN(pipe), e);
  g_object_set(e, "location", "/nonexistent-dir/x.jsonl", nullptr);
  EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  EXPECT_NE(messageOfError(pipe).find("/nonexistent-dir/x.jsonl"), std::string::npos);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
}

TEST(Detect, BinDetectsAndProxiesProperties) {
  GstElement* e = makeElement("dttdetect");
  g_object_set(e, "model", modelPath().c_str(), "threshold", 70.0f, "iou-threshold", 0.3f, nullptr);
  gst_util_set_object_arg(G_OBJECT(e), "nms-mode", "across-objects");
  gfloat thr = 0;
  g_object_get(e, "threshold", &thr, nullptr);
  EXPECT_FLOAT_EQ(thr, 70.0f);
  GstHarness* h = harnessFor(e, GST_VIDEO_FORMAT_I420);
  GstBuffer* out = pushFrame(h, GST_VIDEO_FORMAT_I420);
  const auto dets = dtt::gst::dttDetections(out);
  ASSERT_EQ(dets.size(), 1u);  // NMS leaves one detection of the single object
  EXPECT_GT(iou(cv::Rect2d(dets[0].x, dets[0].y, dets[0].width, dets[0].height), objectBox(0, kAt)), 0.7f);
  GstElement* m = gst_bin_get_by_name(GST_BIN(e), "match");
  guint64 own = 0;
  g_object_get(m, "pyramids-computed", &own, nullptr);
  EXPECT_EQ(own, 0u);  // the bin's gradient took its parameters from the model
  gst_object_unref(m);
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(MetaLibrary, RoundTripWithPoseAndForeignRois) {
  GstBuffer* buf = gst_buffer_new();
  DttDetection d{};
  d.object = "duck";
  d.object_id = 3;
  d.score = 87.25;
  d.x = -10;  // reaches over the left border
  d.y = 20;
  d.width = 50;
  d.height = 40;
  d.template_id = 42;
  d.view_id = 7;
  d.rotation = 30;
  d.scale = 1.25;
  d.has_pose = TRUE;
  for (int i = 0; i < 9; ++i) d.R[i] = i == 0 || i == 4 || i == 8 ? 1 : 0;
  d.t[0] = 1;
  d.t[1] = 2;
  d.t[2] = 600;
  GstVideoRegionOfInterestMeta* roi = dtt_buffer_add_detection(buf, &d, 100, 100);
  EXPECT_EQ(roi->x, 0u);  // the ROI is clipped to the frame
  EXPECT_EQ(roi->w, 40u);
  gst_buffer_add_video_region_of_interest_meta(buf, "face", 1, 2, 3, 4);
  const auto all = dtt::gst::detections(buf);
  ASSERT_EQ(all.size(), 2u);
  const DttDetection& r = all[0];
  EXPECT_TRUE(r.from_dtt);
  EXPECT_STREQ(r.object, "duck");
  EXPECT_EQ(r.x, -10);
  EXPECT_EQ(r.width, 50);
  EXPECT_EQ(r.template_id, 42);
  EXPECT_DOUBLE_EQ(r.score, 87.25);
  EXPECT_DOUBLE_EQ(r.scale, 1.25);
  ASSERT_TRUE(r.has_pose);
  EXPECT_DOUBLE_EQ(r.t[2], 600);
  EXPECT_DOUBLE_EQ(r.R[4], 1);
  const auto j = dtt::toJson(dtt::gst::toRecord(r));
  EXPECT_EQ(j["pose"]["t"][2], 600.0);
  EXPECT_FALSE(all[1].from_dtt);
  EXPECT_STREQ(all[1].object, "face");
  EXPECT_EQ(all[1].template_id, -1);
  EXPECT_EQ(dtt::gst::dttDetections(buf).size(), 1u);
  // Same JSON as the engine for the same match and pose.
  dtt::Model model;
  model.addObject("a");
  model.addObject("b");
  model.addObject("c");
  model.addObject("duck");
  dtt::Template t;
  t.view_id = 7;
  t.rotation = 30;
  t.scale = 1.25;
  t.object_id = 3;
  model.addTemplate(t);
  dtt::Match m;
  m.template_id = 0;
  m.object_id = 3;
  m.score = 87.25f;
  m.box = cv::Rect(-10, 20, 50, 40);
  dtt::Pose p;
  p.valid = true;
  p.t = cv::Vec3d(1, 2, 600);
  const DttDetection fm = dtt::gst::fromMatch(model, m, &p);
  EXPECT_EQ(dtt::toJson(dtt::gst::toRecord(fm)), dtt::detectionToJson(model, m, &p));
  gst_buffer_unref(buf);
}

// Issue 11: rotated boxes, placements, refinement flags and contours ride on the ROI metas.
TEST(Meta, RoundTripsRotatedBoxPlacementAndContour) {
  GstBuffer* buf = gst_buffer_new();
  DttDetection d{};
  d.object = "pin";
  d.object_id = 0;
  d.x = 10;
  d.y = 20;
  d.width = 100;
  d.height = 60;
  d.score = 91.5;
  d.template_id = 3;
  d.rotation = 44.25;
  d.scale = 0.975;
  d.from_dtt = TRUE;
  d.has_rbox = TRUE;
  const double rbox[5] = {60.25, 50.5, 110.0, 24.0, -44.25};
  for (int i = 0; i < 5; ++i) d.rbox[i] = rbox[i];
  d.placed = TRUE;
  d.placement_x = 58.125;
  d.placement_y = 49.875;
  d.refined = TRUE;
  d.fit = 0.82;
  GstVideoRegionOfInterestMeta* roi = dtt_buffer_add_detection(buf, &d, 640, 480);
  ASSERT_NE(roi, nullptr);
  const gfloat xy[6] = {1.5f, 2.5f, 30.0f, 4.0f, 16.0f, 40.25f};
  dtt_detection_set_contour(roi, xy, 3);
  const std::vector<DttDetection> back = dtt::gst::detections(buf);
  ASSERT_EQ(back.size(), 1u);
  const DttDetection& b = back[0];
  EXPECT_TRUE(b.has_rbox);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(b.rbox[i], rbox[i]);
  EXPECT_TRUE(b.placed);
  EXPECT_DOUBLE_EQ(b.placement_x, 58.125);
  EXPECT_DOUBLE_EQ(b.placement_y, 49.875);
  EXPECT_TRUE(b.refined);
  EXPECT_DOUBLE_EQ(b.fit, 0.82);
  gfloat got[6] = {};
  ASSERT_EQ(dtt_detection_get_contour(&b, got, 3), 3u);
  for (int i = 0; i < 6; ++i) EXPECT_FLOAT_EQ(got[i], xy[i]);
  // The JSON record (dttjson, dtt-detect) carries the same fields.
  const nlohmann::json j = dtt::toJson(dtt::gst::toRecord(b));
  EXPECT_NEAR(j["rbox"][4].get<double>(), -44.25, 1e-9);
  EXPECT_NEAR(j["placement"][0].get<double>(), 58.125, 1e-9);
  EXPECT_NEAR(j["rotation"].get<double>(), 44.25, 1e-9);
  EXPECT_EQ(j["refined"], true);
  EXPECT_EQ(j["contour"].size(), 3u);
  const dtt::DetectionRecord r = dtt::recordFromJson(j);
  EXPECT_TRUE(r.has_rbox && r.placed && r.refined);
  EXPECT_NEAR(r.rbox.center.x, 60.25, 1e-3);
  EXPECT_EQ(r.contour.size(), 3u);
  // A ROI without these fields reads as unplaced, with no contour.
  GstBuffer* plain = gst_buffer_new();
  DttDetection p{};
  p.object = "pin";
  p.from_dtt = TRUE;
  dtt_buffer_add_detection(plain, &p, 640, 480);
  const std::vector<DttDetection> pb = dtt::gst::detections(plain);
  ASSERT_EQ(pb.size(), 1u);
  EXPECT_FALSE(pb[0].has_rbox || pb[0].placed || pb[0].refined);
  EXPECT_EQ(dtt_detection_get_contour(&pb[0], nullptr, 0), 0u);
  gst_buffer_unref(plain);
  gst_buffer_unref(buf);
}

TEST(Overlay, DrawsRotatedBoxes) {
  const cv::Size size(320, 240);
  GstHarness* h = harnessFor(makeElement("dttoverlay"), GST_VIDEO_FORMAT_BGR, size);
  gst_util_set_object_arg(G_OBJECT(h->element), "draw", "rbox");
  const cv::Mat frame(size, CV_8UC3, cv::Scalar(128, 128, 128));
  GstVideoInfo info;
  GstBuffer* in = frameBuffer(frame, GST_VIDEO_FORMAT_BGR, &info);
  DttDetection d{};
  d.object = "pin";
  d.score = 90;
  d.from_dtt = TRUE;
  // A thin part at 45 degrees centred at (160, 120): its axis-aligned box is mostly empty.
  d.x = 100;
  d.y = 60;
  d.width = 120;
  d.height = 120;
  d.has_rbox = TRUE;
  const double rbox[5] = {160, 120, 160, 20, 45};
  for (int i = 0; i < 5; ++i) d.rbox[i] = rbox[i];
  dtt_buffer_add_detection(in, &d, size.width, size.height);
  gst_harness_push(h, in);
  GstBuffer* out = gst_harness_pull(h);
  const cv::Mat drawn = bufferToBgr(out, info);
  cv::Mat diff;
  cv::absdiff(drawn, frame, diff);
  cv::Mat changed;
  cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
  // The rotated box's long side runs through (160 + 10 sin45 + t cos45, ...): pixels change near
  // the corner of the rotated box and not at the axis-aligned box's corner.
  cv::Point2f q[4];
  cv::RotatedRect(cv::Point2f(160, 120), cv::Size2f(160, 20), 45).points(q);
  int near_corner = 0;
  for (const cv::Point2f& c : q) near_corner += cv::countNonZero(changed(cv::Rect(cvRound(c.x) - 2, cvRound(c.y) - 2, 5, 5)) > 40) > 0;
  EXPECT_EQ(near_corner, 4);
  // The corner of the rotated box's own axis-aligned box farthest from it stays untouched.
  const std::vector<cv::Point2f> poly(q, q + 4);
  const cv::Rect bb = cv::RotatedRect(cv::Point2f(160, 120), cv::Size2f(160, 20), 45).boundingRect();
  cv::Point far = bb.tl();
  double far_d = 0;
  for (const cv::Point c : {bb.tl(), cv::Point(bb.br().x - 1, bb.y), cv::Point(bb.x, bb.br().y - 1), bb.br() - cv::Point(1, 1)})
    if (const double dist = -cv::pointPolygonTest(poly, cv::Point2f(c), true); dist > far_d) { far_d = dist; far = c; }
  ASSERT_GT(far_d, 30);
  EXPECT_EQ(cv::countNonZero(changed(cv::Rect(far.x - 2, far.y - 2, 5, 5) & cv::Rect(0, 0, 320, 240)) > 40), 0)
      << "nothing at the axis-aligned box's corner";
  EXPECT_EQ(cv::countNonZero(changed(cv::Rect(0, 0, 320, 50)) > 40), 0) << "no label: draw=rbox only";
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(Elements, RefineOverlapAndDrawProperties) {
  GstElement* m = makeElement("dttmatch");
  gst_util_set_object_arg(G_OBJECT(m), "refine", "full");
  gint refine = -1;
  g_object_get(m, "refine", &refine, nullptr);
  EXPECT_EQ(refine, static_cast<gint>(dtt::RefineMode::Full));
  gfloat min_fit = 0;
  g_object_get(m, "min-fit", &min_fit, nullptr);
  EXPECT_FLOAT_EQ(min_fit, dtt::RefineOptions().min_fit);
  gst_object_unref(m);
  GstElement* n = makeElement("dttnms");
  gst_util_set_object_arg(G_OBJECT(n), "overlap", "mask");
  gint overlap = -1;
  g_object_get(n, "overlap", &overlap, nullptr);
  EXPECT_EQ(overlap, static_cast<gint>(dtt::NmsOverlap::Mask));
  gst_object_unref(n);
  GstElement* o = makeElement("dttoverlay");
  gst_util_set_object_arg(G_OBJECT(o), "draw", "contour+rbox+label");
  guint draw = 0;
  g_object_get(o, "draw", &draw, nullptr);
  EXPECT_EQ(draw, static_cast<guint>(dtt::kDrawContour | dtt::kDrawRotatedBox | dtt::kDrawLabel));
  g_object_set(o, "draw-labels", FALSE, nullptr);  // the older boolean clears its flag
  g_object_get(o, "draw", &draw, nullptr);
  EXPECT_EQ(draw, static_cast<guint>(dtt::kDrawContour | dtt::kDrawRotatedBox));
  gst_object_unref(o);
  // dttdetect forwards them.
  GstElement* b = makeElement("dttdetect");
  gst_util_set_object_arg(G_OBJECT(b), "refine", "fast");
  gst_util_set_object_arg(G_OBJECT(b), "nms-overlap", "rbox");
  g_object_get(b, "refine", &refine, "nms-overlap", &overlap, nullptr);
  EXPECT_EQ(refine, static_cast<gint>(dtt::RefineMode::Fast));
  EXPECT_EQ(overlap, static_cast<gint>(dtt::NmsOverlap::RotatedBox));
  gst_object_unref(b);
}
