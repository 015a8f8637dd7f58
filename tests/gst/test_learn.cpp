// Online learning in the pipeline: dttlearn from every region source, its messages, saves and
// bad settings; a learning pipeline killed while it saves; dttmatch watch-model reloading while
// frames flow (and through a tee, detecting what is being learnt).
#include "gst_test_util.hpp"

#include "dtt/gst/detections.hpp"
#include "dtt/model.hpp"

#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/video/gstvideometa.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

extern char** environ;

using namespace dtt::test;

namespace {

constexpr int kFps = 10;
const cv::Size kSize(320, 240);

// Frame `i` of a turntable clip: the arrow turning 5 degrees a frame about the frame's centre,
// on clutter that changes every frame. `box` gets the arrow's box.
cv::Mat turntable(int i, cv::Rect* box = nullptr, cv::Mat* mask_out = nullptr, int background = -1) {
  cv::Mat frame = background < 0 ? makeFrame(kSize, {}, 500 + i)
                                 : cv::Mat(kSize, CV_8UC3, cv::Scalar::all(background));
  cv::Mat mask;
  const cv::Mat obj = drawObject(0, &mask);
  const cv::Point2f c(obj.cols * 0.5f, obj.rows * 0.5f);
  cv::Mat M = cv::getRotationMatrix2D(c, 5.0 * i, 1.0);
  M.at<double>(0, 2) += kSize.width * 0.5 - c.x;
  M.at<double>(1, 2) += kSize.height * 0.5 - c.y;
  cv::Mat rimg, rmask;
  cv::warpAffine(obj, rimg, M, kSize, cv::INTER_LINEAR);
  cv::warpAffine(mask, rmask, M, kSize, cv::INTER_NEAREST);
  rimg.copyTo(frame, rmask);
  if (box) *box = cv::boundingRect(rmask);
  if (mask_out) *mask_out = rmask;
  return frame;
}

std::string srcCaps() { return rawCaps(GST_VIDEO_FORMAT_BGR, kSize.width, kSize.height, kFps); }

void push(GstElement* appsrc, GstBuffer* buf, int index) {
  GST_BUFFER_PTS(buf) = gst_util_uint64_scale(index, GST_SECOND, kFps);
  GST_BUFFER_DURATION(buf) = GST_SECOND / kFps;
  ASSERT_EQ(gst_app_src_push_buffer(GST_APP_SRC(appsrc), buf), GST_FLOW_OK);
}

// What the bus said while a pipeline ran to EOS.
struct BusLog {
  std::string error;  // "" on EOS
  std::vector<std::string> warnings;
  std::vector<GstStructure*> elements;  // element messages, owned
  ~BusLog() {
    for (GstStructure* s : elements) gst_structure_free(s);
  }
  int count(const char* name) const {
    int n = 0;
    for (const GstStructure* s : elements) n += gst_structure_has_name(s, name);
    return n;
  }
};

void runLogged(GstElement* pipe, BusLog& log, double timeout_s = 60) {
  GstBus* bus = gst_element_get_bus(pipe);
  const gint64 end = g_get_monotonic_time() + static_cast<gint64>(timeout_s * G_USEC_PER_SEC);
  for (;;) {
    const gint64 left = end - g_get_monotonic_time();
    if (left <= 0) {
      log.error = "timeout";
      break;
    }
    GstMessage* msg = gst_bus_timed_pop_filtered(
        bus, static_cast<GstClockTime>(left) * GST_USECOND,
        static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR | GST_MESSAGE_WARNING | GST_MESSAGE_ELEMENT));
    if (!msg) continue;
    const GstMessageType type = GST_MESSAGE_TYPE(msg);
    if (type == GST_MESSAGE_ELEMENT) {
      log.elements.push_back(gst_structure_copy(gst_message_get_structure(msg)));
    } else if (type == GST_MESSAGE_WARNING || type == GST_MESSAGE_ERROR) {
      GError* err = nullptr;
      gchar* dbg = nullptr;
      (type == GST_MESSAGE_WARNING ? gst_message_parse_warning : gst_message_parse_error)(msg, &err, &dbg);
      const std::string text = std::string(err->message) + " | " + (dbg ? dbg : "");
      g_error_free(err);
      g_free(dbg);
      if (type == GST_MESSAGE_WARNING) log.warnings.push_back(text);
      else log.error = text;
    }
    gst_message_unref(msg);
    if (type == GST_MESSAGE_EOS || type == GST_MESSAGE_ERROR) break;
  }
  gst_object_unref(bus);
}

// Pushes `frames` turntable frames through "appsrc ! <chain> ! fakesink" and runs it to EOS.
void learnClip(const std::string& chain, int frames, BusLog& log, const std::function<GstBuffer*(int)>& make = {}) {
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" + srcCaps() + "\" ! " + chain +
                            " ! fakesink sync=false");
  GstElement* src = byName(pipe, "src");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  for (int i = 0; i < frames; ++i)
    push(src, make ? make(i) : frameBuffer(turntable(i), GST_VIDEO_FORMAT_BGR), i);
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  runLogged(pipe, log);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(pipe);
}

std::string fresh(const std::string& name) {
  const std::string p = scratchDir() + "/" + name;
  std::filesystem::remove(p);
  return p;
}

// A regions file of the turntable's boxes, one line a frame.
std::string turntableRegions(int frames) {
  const std::string p = scratchDir() + "/turntable-regions.txt";
  std::ofstream f(p);
  for (int i = 0; i < frames; ++i) {
    cv::Rect b;
    turntable(i, &b);
    f << b.x << "," << b.y << "," << b.width << "," << b.height << "\n";
  }
  return p;
}

TEST(Learn, FromARegionsFileSavesEveryTemplateWithMessages) {
  constexpr int kFrames = 36;
  const std::string model = fresh("learn-file.dtt");
  // Another object is in the file already: it must survive.
  makeModel(model, {1});
  BusLog log;
  learnClip("dttlearn name=l object=arrow save-every=4 region-source=file regions=" + turntableRegions(kFrames) +
                " model=" + model,
            kFrames, log);
  ASSERT_EQ(log.error, "");
  EXPECT_TRUE(log.warnings.empty()) << log.warnings.front();
  const int learnt = log.count("dttlearn-template");
  EXPECT_GT(learnt, 8) << "a turning object shows new views";
  EXPECT_GE(log.count("dttlearn-saved"), learnt / 4) << "a save every 4 templates, plus EOS";
  // The messages count up and say how different each template was.
  int last = 0;
  for (const GstStructure* s : log.elements) {
    if (!gst_structure_has_name(s, "dttlearn-template")) continue;
    int templates = 0;
    float diff = 0;
    ASSERT_TRUE(gst_structure_get_int(s, "templates", &templates));
    ASSERT_TRUE(gst_structure_get(s, "difference", G_TYPE_FLOAT, &diff, nullptr));
    EXPECT_EQ(templates, last + 1);
    EXPECT_GE(diff, 6.0f);
    EXPECT_STREQ(gst_structure_get_string(s, "object"), "arrow");
    last = templates;
  }
  const dtt::Model m = dtt::loadModel(model);
  ASSERT_EQ(m.objects.size(), 2u);
  EXPECT_EQ(m.objects[0].name, "cross");
  EXPECT_GT(m.templateCount(0), 0);
  EXPECT_EQ(m.templateCount(1), learnt) << "every learnt template is in the file at EOS";
  // Learning the same clip again adds (almost) nothing: it has those views already.
  BusLog again;
  learnClip("dttlearn object=arrow region-source=file regions=" + turntableRegions(kFrames) + " model=" + model,
            kFrames, again);
  ASSERT_EQ(again.error, "");
  EXPECT_LE(again.count("dttlearn-template"), 1);
}

int learntAt(float min_difference) {
  BusLog log;
  learnClip("dttlearn object=arrow region-source=file save-every=0 min-difference=" + std::to_string(min_difference) +
                " regions=" + turntableRegions(36) + " model=" + fresh("learn-md.dtt"),
            36, log);
  EXPECT_EQ(log.error, "");
  return log.count("dttlearn-template");
}

TEST(Learn, ReplaceStartsTheObjectOver) {
  const std::string model = fresh("learn-replace.dtt");
  makeModel(model, {0, 1});  // an "arrow" from the training image, and a "cross"
  const dtt::Model before = dtt::loadModel(model);
  const int old_arrow = before.templateCount(0), cross = before.templateCount(1);
  ASSERT_GT(old_arrow, 0);
  BusLog log;
  learnClip("dttlearn object=arrow replace=true learn-frames=8 region-source=file regions=" + turntableRegions(36) +
                " model=" + model,
            12, log);
  ASSERT_EQ(log.error, "");
  const dtt::Model m = dtt::loadModel(model);
  EXPECT_EQ(m.templateCount(0), log.count("dttlearn-template")) << "only what was learnt now";
  EXPECT_EQ(m.templateCount(1), cross) << "the other object is untouched";
  EXPECT_EQ(dtt::validateModel(m), "");
}

TEST(Learn, LearnFramesStopsLearningAndSaves) {
  const std::string model = fresh("learn-frames.dtt");
  BusLog log;
  learnClip("dttlearn object=arrow save-every=0 learn-frames=12 region-source=file regions=" + turntableRegions(36) +
                " model=" + model,
            36, log);
  ASSERT_EQ(log.error, "");
  ASSERT_GT(log.count("dttlearn-template"), 0);
  for (const GstStructure* s : log.elements) {
    guint64 frame = 0;
    if (gst_structure_has_name(s, "dttlearn-template") && gst_structure_get_uint64(s, "frame", &frame)) {
      EXPECT_LT(frame, 12u);
    }
  }
  EXPECT_EQ(log.count("dttlearn-saved"), 1) << "saved once, when frame 12 went by (nothing new at EOS)";
  EXPECT_EQ(dtt::loadModel(model).templateCount(0), log.count("dttlearn-template"));
}

TEST(Learn, DttMethodAndCascadesRebuiltInTheBackground) {
  // method=dtt picks each template's features against the negative pool; cascades=true builds
  // the object's cascades when learning stops (here after learn-frames, mid-stream) and on the
  // rebuild-cascades action (here at frame 20), in the worker: frames keep flowing meanwhile.
  const std::string model = fresh("learn-dtt.dtt");
  constexpr int kFrames = 60;
  GstElement* pipe = launch("appsrc name=src format=time block=true max-bytes=2000000 caps=\"" + srcCaps() +
                            "\" ! dttlearn name=l object=arrow method=dtt cascades=true features=40 learn-frames=36 "
                            "region-source=file regions=" + turntableRegions(36) + " model=" + model +
                            " ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  GstElement* l = byName(pipe, "l");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::thread pusher([&]() {
    for (int i = 0; i < kFrames; ++i) push(src, frameBuffer(turntable(i), GST_VIDEO_FORMAT_BGR), i);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  });
  int received = 0;
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    if (++received == 20) g_signal_emit_by_name(l, "rebuild-cascades");
    gst_sample_unref(s);
  }
  pusher.join();
  EXPECT_EQ(received, kFrames);
  guint64 saves = 0;
  g_object_get(l, "saves", &saves, nullptr);
  EXPECT_GE(saves, 2u) << "one save after each rebuild";
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(l);
  const dtt::Model m = dtt::loadModel(model);
  ASSERT_GT(m.templateCount(0), 3);
  for (const dtt::Template& t : m.templates)
    for (const dtt::TemplateLevel& l : t.levels) EXPECT_LE(l.features.size(), 40u) << "DTT keeps `features` of twice as many";
  int cascades = 0;
  for (const dtt::Cascade& c : m.cascades) cascades += c.object_id == 0;
  EXPECT_GT(cascades, 0) << "cascades built when learning stopped (learn-frames)";
  EXPECT_EQ(m.calibration.size(), m.templates.size()) << "and the scores calibrated";
  EXPECT_EQ(dtt::validateModel(m), "");
  for (GstElement* e : {src, sink, pipe}) gst_object_unref(e);
}

TEST(Learn, KeptCountFallsAsMinDifferenceRises) {
  const int a = learntAt(2), b = learntAt(6), c = learntAt(20), d = learntAt(40);
  std::printf("templates of 36 turntable frames at min-difference 2/6/20/40 %%: %d %d %d %d\n", a, b, c, d);
  EXPECT_GE(a, b);
  EXPECT_GE(b, c);
  EXPECT_GE(c, d);
  EXPECT_LT(d, a);
  EXPECT_GT(d, 0);
}

TEST(Learn, FromRoiMetaRectAndAutoRegions) {
  // roi: an application's ROI named after the object on each frame (and a decoy of another type).
  {
    const std::string model = fresh("learn-roi.dtt");
    BusLog log;
    learnClip("dttlearn object=arrow region-source=roi model=" + model, 12, log, [](int i) {
      cv::Rect b;
      GstBuffer* buf = frameBuffer(turntable(i, &b), GST_VIDEO_FORMAT_BGR);
      gst_buffer_add_video_region_of_interest_meta(buf, "decoy", 0, 0, 60, 60);
      gst_buffer_add_video_region_of_interest_meta(buf, "arrow", b.x, b.y, b.width, b.height);
      return buf;
    });
    ASSERT_EQ(log.error, "");
    EXPECT_GT(log.count("dttlearn-template"), 2);
    EXPECT_EQ(dtt::loadModel(model).templateCount(0), log.count("dttlearn-template"));
  }
  // roi with no ROI of that name and several others: nothing is learnt, nothing is written.
  {
    const std::string model = fresh("learn-roi-none.dtt");
    BusLog log;
    learnClip("dttlearn object=arrow region-source=roi model=" + model, 4, log, [](int i) {
      GstBuffer* buf = frameBuffer(turntable(i), GST_VIDEO_FORMAT_BGR);
      gst_buffer_add_video_region_of_interest_meta(buf, "a", 0, 0, 60, 60);
      gst_buffer_add_video_region_of_interest_meta(buf, "b", 100, 100, 60, 60);
      return buf;
    });
    ASSERT_EQ(log.error, "");
    EXPECT_EQ(log.count("dttlearn-template"), 0);
    EXPECT_FALSE(std::filesystem::exists(model));
  }
  // rect: a still object in a fixed rectangle gives one template.
  {
    const std::string model = fresh("learn-rect.dtt");
    cv::Rect b;
    const cv::Mat still = turntable(3, &b);
    BusLog log;
    char rect[64];
    std::snprintf(rect, sizeof rect, "%d,%d,%d,%d", b.x - 4, b.y - 4, b.width + 8, b.height + 8);
    learnClip(std::string("dttlearn object=arrow region-source=rect rect=") + rect + " model=" + model, 10, log,
              [&](int) { return frameBuffer(still, GST_VIDEO_FORMAT_BGR); });
    ASSERT_EQ(log.error, "");
    EXPECT_EQ(log.count("dttlearn-template"), 1);
  }
  // auto: the object on a uniform background, segmented; in I420 (no BGR frames needed).
  {
    const std::string model = fresh("learn-auto.dtt");
    BusLog log;
    learnClip("videoconvert ! video/x-raw,format=I420 ! dttlearn object=arrow region-source=auto model=" + model, 18,
              log, [](int i) { return frameBuffer(turntable(i, nullptr, nullptr, 60), GST_VIDEO_FORMAT_BGR); });
    ASSERT_EQ(log.error, "");
    EXPECT_GT(log.count("dttlearn-template"), 3);
    // Auto regions are the silhouette: the messages' boxes hug the arrow.
    for (const GstStructure* s : log.elements) {
      if (!gst_structure_has_name(s, "dttlearn-template")) continue;
      guint64 frame = 0;
      int x = 0, y = 0, w = 0, h = 0;
      gst_structure_get(s, "frame", G_TYPE_UINT64, &frame, "x", G_TYPE_INT, &x, "y", G_TYPE_INT, &y, "width",
                        G_TYPE_INT, &w, "height", G_TYPE_INT, &h, nullptr);
      cv::Rect truth;
      turntable(static_cast<int>(frame), &truth);
      EXPECT_GT(iou(cv::Rect(x, y, w, h), truth), 0.8) << "frame " << frame;
    }
  }
}

TEST(Learn, OddFrameSizesAndEveryFormat) {
  // Odd sizes in the subsampled formats, grey frames (no colour samples), packed 4-byte layouts.
  cv::Rect b;
  turntable(0, &b);
  char rect[64];
  std::snprintf(rect, sizeof rect, "%d,%d,%d,%d", b.x - 6, b.y - 6, b.width + 12, b.height + 12);
  for (const char* caps : {"format=I420,width=321,height=241", "format=NV12,width=319,height=240",
                           "format=GRAY8,width=321,height=241", "format=BGRx,width=320,height=240"}) {
    const std::string model = fresh("learn-odd.dtt");
    BusLog log;
    learnClip(std::string("videoconvert ! videoscale ! video/x-raw,") + caps +
                  " ! dttlearn object=arrow region-source=rect rect=" + rect + " model=" + model,
              12, log);
    ASSERT_EQ(log.error, "") << caps;
    EXPECT_GT(log.count("dttlearn-template"), 1) << caps;
    const dtt::Model m = dtt::loadModel(model);
    const bool grey = std::string(caps).find("GRAY8") != std::string::npos;
    for (const dtt::Template& t : m.templates) EXPECT_EQ(t.colors.empty(), grey) << caps;
  }
}

TEST(Learn, LearningOffPassesFramesAndOverlayDrawsTheCount) {
  const std::string model = fresh("learn-overlay.dtt");
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" + srcCaps() +
                            "\" ! dttlearn name=l object=arrow region-source=file regions=" + turntableRegions(20) +
                            " model=" + model + " ! videoconvert ! dttoverlay ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  GstElement* l = byName(pipe, "l");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::thread pusher([&]() {
    for (int i = 0; i < 20; ++i) push(src, frameBuffer(turntable(i), GST_VIDEO_FORMAT_BGR), i);
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  });
  int received = 0, drawn = 0, at_off = -1;
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    GstBuffer* buf = gst_sample_get_buffer(s);
    GstVideoInfo info;
    gst_video_info_from_caps(&info, gst_sample_get_caps(s));
    const cv::Mat bgr = bufferToBgr(buf, info);
    const cv::Mat raw = turntable(received);
    // The count is written at the top left: those pixels differ from the input frame.
    cv::Mat diff;
    cv::absdiff(bgr(cv::Rect(0, 0, 200, 28)), raw(cv::Rect(0, 0, 200, 28)), diff);
    drawn += cv::countNonZero(diff.reshape(1) > 60) > 20;
    if (++received == 10) {
      g_object_set(l, "learning", FALSE, nullptr);
      g_object_get(l, "templates", &at_off, nullptr);
    }
    gst_sample_unref(s);
  }
  pusher.join();
  EXPECT_EQ(received, 20);
  EXPECT_EQ(drawn, 20) << "every frame shows the learning state";
  int final_count = 0;
  guint64 saves = 0;
  g_object_get(l, "templates", &final_count, "saves", &saves, nullptr);
  EXPECT_GT(at_off, 0);
  EXPECT_LE(final_count, at_off + 1) << "at most the frame in flight learns after learning=false";
  EXPECT_GE(saves, 1u) << "turning learning off saves";
  gst_element_set_state(pipe, GST_STATE_NULL);
  EXPECT_EQ(dtt::loadModel(model).templateCount(0), final_count);
  for (GstElement* e : {src, sink, l, pipe}) gst_object_unref(e);
}

// The state change fails with an error naming what is wrong; an unreadable model file is left as
// it was.
std::string startError(const std::string& element) {
  BusLog log;
  GstElement* pipe = launch("videotestsrc num-buffers=2 ! video/x-raw,format=BGR,width=64,height=48 ! " + element +
                            " ! fakesink");
  if (!pipe) return "no pipeline";
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  runLogged(pipe, log, 20);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  return log.error;
}

TEST(Learn, BadSettingsFailWithAClearError) {
  const std::string model = fresh("learn-bad.dtt");
  EXPECT_NE(startError("dttlearn model=" + model).find("No object name"), std::string::npos);
  EXPECT_NE(startError("dttlearn object=a").find("No model file"), std::string::npos);
  EXPECT_NE(startError("dttlearn object=a region-source=rect model=" + model).find("rect property"),
            std::string::npos);
  EXPECT_NE(startError("dttlearn object=a region-source=file model=" + model).find("regions property"),
            std::string::npos);
  const std::string err = startError("dttlearn object=a region-source=file regions=/nonexistent/r.txt model=" + model);
  EXPECT_NE(err.find("/nonexistent/r.txt"), std::string::npos) << err;
  const std::string bad_regions = scratchDir() + "/bad-regions.txt";
  std::ofstream(bad_regions) << "1,2,3,4\n1,2,3\n";
  EXPECT_NE(startError("dttlearn object=a region-source=file regions=" + bad_regions + " model=" + model)
                .find("bad-regions.txt:2:"),
            std::string::npos);
  // A corrupt model file is refused and left untouched.
  const std::string corrupt = fresh("learn-corrupt.dtt");
  std::ofstream(corrupt) << "DTTMODEL but not really";
  const auto before = std::filesystem::file_size(corrupt);
  const std::string cerr = startError("dttlearn object=a region-source=auto model=" + corrupt);
  EXPECT_NE(cerr.find("refusing to write over it"), std::string::npos) << cerr;
  EXPECT_EQ(std::filesystem::file_size(corrupt), before);
  // A bad rect is refused with a warning and changes nothing.
  GstElement* l = gst_element_factory_make("dttlearn", nullptr);
  g_object_set(l, "rect", "10,10,50,50", nullptr);
  g_object_set(l, "rect", "10,10,-5,50", nullptr);
  gchar* rect = nullptr;
  g_object_get(l, "rect", &rect, nullptr);
  EXPECT_STREQ(rect, "10,10,50,50");
  g_free(rect);
  gst_object_unref(l);
  EXPECT_FALSE(std::filesystem::exists(model));
}

// Runs a pipeline in a child process: this test binary again (the same build, sanitizers
// included) with DTT_TEST_CHILD_PIPELINE set (tests/gst/test_main.cpp). Returns its pid.
pid_t spawnPipeline(const std::string& description) {
  std::vector<std::string> env_strings = {"DTT_TEST_CHILD_PIPELINE=" + description};
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "DTT_TEST_CHILD_PIPELINE=", 24) != 0) env_strings.emplace_back(*e);
  std::vector<char*> envp;
  for (std::string& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  char* argv[] = {self.data(), nullptr};
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv, envp.data()), 0);
  return pid;
}

TEST(Learn, KilledWhileSavingLeavesALoadableModel) {
  // A learning pipeline that saves after every template (snow: every frame is new), killed with
  // SIGKILL at random moments, again and again on the same file. Every time the file must load,
  // keep the other object, and never shrink.
  const std::string model = fresh("learn-kill.dtt");
  makeModel(model, {1});
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> after_ms(0, 400);
  size_t last = 0;
  int killed_running = 0;
  for (int round = 0; round < 8; ++round) {
    const auto before = std::filesystem::last_write_time(model);
    const pid_t pid = spawnPipeline(
        "videotestsrc pattern=snow num-buffers=100000 ! video/x-raw,format=GRAY8,width=320,height=240 ! dttlearn "
        "object=snow save-every=1 max-templates=0 region-source=rect rect=40,40,200,160 model=" + model +
        " ! fakesink");
    ASSERT_GT(pid, 0);
    // Once the child saves (a slow build, e.g. under ASan, takes a while to start), it saves
    // without pause: then kill it at a random moment.
    for (int waited = 0; waited < 6000 && std::filesystem::last_write_time(model) == before; ++waited)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(after_ms(rng)));
    killed_running += ::kill(pid, SIGKILL) == 0;
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(std::filesystem::exists(model));
    dtt::Model m;
    ASSERT_NO_THROW(m = dtt::loadModel(model)) << "round " << round;
    ASSERT_EQ(m.objects[0].name, "cross");
    EXPECT_GE(m.templates.size(), last) << "round " << round;
    last = m.templates.size();
  }
  EXPECT_EQ(killed_running, 8);
  EXPECT_GT(last, 20u) << "the children did learn and save";
  // Temporary files of killed writers are cleaned by the next save.
  int leftovers = 0;
  for (const auto& e : std::filesystem::directory_iterator(scratchDir()))
    leftovers += e.path().filename().string().rfind("learn-kill.dtt.tmp", 0) == 0;
  std::printf("%zu templates after 8 kills; %d temporary file(s) of the last writer left\n", last, leftovers);
  EXPECT_LE(leftovers, 1);
}

// A model file written by another thread again and again (a complete new version each time, now
// and then a torn one in place) while frames flow through dttmatch watch-model=true.
TEST(WatchModel, ReloadsBetweenFramesDropsNoneAndNeverUsesATornFile) {
  const std::string a = makeModel(scratchDir() + "/watch-a.dtt", {0});
  const std::string b = makeModel(scratchDir() + "/watch-b.dtt", {0, 1});
  auto bytes = [](const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    return std::vector<char>(std::istreambuf_iterator<char>(f), {});
  };
  const std::vector<char> ab = bytes(a), bb = bytes(b);
  const std::string watched = fresh("watched.dtt");
  std::filesystem::copy_file(a, watched);
  constexpr int kFrames = 120;
  GstElement* pipe = launch("appsrc name=src format=time block=true max-bytes=2000000 caps=\"" + srcCaps() +
                            "\" ! dttgradient ! dttmatch name=m watch-model=true watch-interval=15 threshold=85 model=" +
                            watched + " ! dttnms ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  GstElement* m = byName(pipe, "m");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::atomic<bool> done{false};
  std::atomic<int> versions{0}, torn{0};
  std::thread writer([&]() {
    for (int k = 0; !done; ++k) {
      if (k % 5 == 4) {
        // In place, cut short: what a careless copy leaves for a moment.
        std::ofstream f(watched, std::ios::binary | std::ios::trunc);
        f.write(bb.data(), static_cast<std::streamsize>(bb.size() / 2));
        ++torn;
      } else {
        const std::vector<char>& v = k % 2 ? bb : ab;
        const std::string tmp = watched + ".writing";
        std::ofstream(tmp, std::ios::binary).write(v.data(), static_cast<std::streamsize>(v.size()));
        std::filesystem::rename(tmp, watched);
        ++versions;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(40));
    }
  });
  std::thread pusher([&]() {
    for (int i = 0; i < kFrames; ++i) {
      push(src, frameBuffer(makeFrame(kSize, {{40, 60}, {180, 120}}, 900 + i, {0, 1}), GST_VIDEO_FORMAT_BGR), i);
      std::this_thread::sleep_for(std::chrono::milliseconds(8));
    }
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  });
  int received = 0, with_arrow = 0, with_cross = 0;
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    bool arrow = false, cross = false;
    for (const auto& d : dtt::gst::dttDetections(gst_sample_get_buffer(s))) {
      arrow |= std::string(d.object) == "arrow";
      cross |= std::string(d.object) == "cross";
    }
    with_arrow += arrow;
    with_cross += cross;
    ++received;
    gst_sample_unref(s);
  }
  done = true;
  pusher.join();
  writer.join();
  guint64 swaps = 0, failures = 0;
  g_object_get(m, "model-swaps", &swaps, "reload-failures", &failures, nullptr);
  std::printf("%d frames; %d versions and %d torn writes; %" G_GUINT64_FORMAT " swaps, %" G_GUINT64_FORMAT
              " failed reloads; cross seen in %d frames\n",
              received, versions.load(), torn.load(), swaps, failures, with_cross);
  EXPECT_EQ(received, kFrames) << "no frame dropped";
  EXPECT_EQ(with_arrow, kFrames) << "every frame matched on a complete model (both have the arrow)";
  EXPECT_GT(swaps, 2u);
  EXPECT_GT(with_cross, 0) << "the two-object version was used";
  EXPECT_LT(with_cross, kFrames) << "and so was the one-object version";
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement* e : {src, sink, m, pipe}) gst_object_unref(e);
}

TEST(WatchModel, DttdetectWaitsForAModelNotWrittenYet) {
  const std::string model = fresh("watch-later.dtt");
  GstElement* pipe = launch("appsrc name=src format=time block=true caps=\"" + srcCaps() +
                            "\" ! dttdetect watch-model=true watch-interval=20 threshold=85 model=" + model +
                            " ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  auto detectsArrow = [&](int i) {
    push(src, frameBuffer(makeFrame(kSize, {{60, 50}}, 700 + i), GST_VIDEO_FORMAT_BGR), i);
    GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink));
    EXPECT_NE(s, nullptr);
    if (!s) return false;
    bool found = false;
    for (const auto& d : dtt::gst::dttDetections(gst_sample_get_buffer(s))) found |= std::string(d.object) == "arrow";
    gst_sample_unref(s);
    return found;
  };
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(detectsArrow(i)) << "no model yet";
  makeModel(scratchDir() + "/watch-later.tmp", {0});
  std::filesystem::rename(scratchDir() + "/watch-later.tmp", model);
  bool found = false;
  for (int i = 5; i < 60 && !found; ++i) {
    found = detectsArrow(i);
    if (!found) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(found) << "the model appeared and was picked up";
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  EXPECT_EQ(runToEos(pipe, 20), "");
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstElement* e : {src, sink, pipe}) gst_object_unref(e);
}

TEST(WatchModel, DetectsWhatATeeBranchIsLearning) {
  // One pipeline: a tee feeds dttlearn (into a file that does not exist yet) and a dttmatch
  // watching that file. The object turns on clutter; early frames find nothing, later ones it.
  const std::string model = fresh("learn-tee.dtt");
  constexpr int kFrames = 80;
  GstElement* pipe = launch(
      "appsrc name=src format=time block=true max-bytes=2000000 caps=\"" + srcCaps() +
      "\" ! tee name=t t. ! queue ! dttlearn object=arrow save-every=2 region-source=file regions=" +
      turntableRegions(kFrames) + " model=" + model +
      " ! fakesink sync=false t. ! queue ! dttgradient ! dttmatch name=m watch-model=true watch-interval=20 "
      "threshold=80 model=" + model + " ! dttnms ! appsink name=sink sync=false");
  GstElement* src = byName(pipe, "src");
  GstElement* sink = byName(pipe, "sink");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  std::thread pusher([&]() {
    // Two turns: the second is seen with what the first taught.
    for (int i = 0; i < kFrames; ++i) {
      push(src, frameBuffer(turntable(i % 72), GST_VIDEO_FORMAT_BGR), i);
      std::this_thread::sleep_for(std::chrono::milliseconds(15));
    }
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  });
  std::vector<int> hit;
  while (GstSample* s = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    cv::Rect truth;
    turntable(static_cast<int>(hit.size()) % 72, &truth);
    bool ok = false;
    for (const auto& d : dtt::gst::dttDetections(gst_sample_get_buffer(s)))
      ok |= iou(cv::Rect2d(d.x, d.y, d.width, d.height), truth) >= 0.5;
    hit.push_back(ok);
    gst_sample_unref(s);
  }
  pusher.join();
  ASSERT_EQ(hit.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(hit[0], 0) << "nothing is known before the first save";
  int late = 0;
  for (int i = kFrames - 8; i < kFrames; ++i) late += hit[i];
  EXPECT_GE(late, 6) << "frames of the second turn are found";
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(sink);
  gst_object_unref(pipe);
}

}  // namespace
