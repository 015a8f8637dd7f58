#include "gst_test_util.hpp"

#include "dtt/train.hpp"

#include <glib/gstdio.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstdlib>
#include <random>

namespace dtt::test {
namespace {

std::string g_scratch;

std::vector<cv::Point> objectOutline(int kind) {
  if (kind == 0)  // arrow pointing right
    return {{5, 25}, {45, 25}, {45, 5}, {80, 35}, {45, 65}, {45, 45}, {5, 45}};
  return {{30, 5}, {50, 5}, {50, 25}, {75, 25}, {75, 45}, {50, 45}, {50, 65}, {42, 65},
          {42, 55}, {38, 55}, {38, 65}, {30, 65}, {30, 45}, {5, 45}, {5, 25}, {30, 25}};  // notched cross
}

const cv::Size kObjectCanvas(86, 72);

}  // namespace

void initGstForTests(int* argc, char*** argv, const char* binary_name) {
  const std::string build = DTT_BUILD_ROOT;
  g_scratch = build + "/tests/gst/scratch-" + binary_name;
  g_mkdir_with_parents(g_scratch.c_str(), 0755);
  setenv("GST_PLUGIN_PATH", (build + "/plugins/dtt").c_str(), 1);
  setenv("GST_REGISTRY", (g_scratch + "/registry.bin").c_str(), 1);
  setenv("GST_REGISTRY_FORK", "no", 1);
  gst_init(argc, argv);
  g_log_set_always_fatal(static_cast<GLogLevelFlags>(G_LOG_LEVEL_CRITICAL | G_LOG_LEVEL_ERROR));
  GstPlugin* plugin = gst_registry_find_plugin(gst_registry_get(), "dtt");
  const char* file = plugin ? gst_plugin_get_filename(plugin) : nullptr;
  if (!file || std::string(file).rfind(build, 0) != 0) {
    std::fprintf(stderr, "the dtt plugin loaded is %s, not the one in %s\n", file ? file : "(none)", build.c_str());
    std::abort();
  }
  gst_object_unref(plugin);
}

std::string scratchDir() { return g_scratch; }

std::string dataDir() {
  const char* env = std::getenv("DTT_DATA");
  return env && *env ? env : DTT_DATA_DEFAULT;
}

cv::Mat drawObject(int kind, cv::Mat* mask, int background) {
  cv::Mat img(kObjectCanvas, CV_8UC3, cv::Scalar::all(background));
  cv::Mat m = cv::Mat::zeros(kObjectCanvas, CV_8U);
  const std::vector<std::vector<cv::Point>> poly = {objectOutline(kind)};
  cv::fillPoly(m, poly, cv::Scalar(255));
  if (kind == 0) cv::circle(m, {25, 35}, 6, cv::Scalar(0), cv::FILLED);
  img.setTo(kind == 0 ? cv::Scalar(30, 40, 220) : cv::Scalar(200, 60, 20), m);
  if (mask) *mask = m;
  return img;
}

cv::Rect objectBox(int kind, cv::Point at) {
  cv::Mat mask;
  drawObject(kind, &mask);
  const cv::Rect r = cv::boundingRect(mask);
  return r + at;
}

cv::Mat makeFrame(cv::Size size, const std::vector<cv::Point>& at, unsigned seed, const std::vector<int>& kinds) {
  std::mt19937 rng(seed);
  cv::Mat frame(size, CV_8UC3);
  // Smooth shading plus clutter: random small discs and thin lines that are not the objects.
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      frame.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(110 + 40 * x / size.width),
                                            static_cast<uint8_t>(120 + 30 * y / size.height), 130);
  std::uniform_int_distribution<int> px(0, size.width - 1), py(0, size.height - 1), col(40, 220), rad(3, 9);
  const int clutter = size.area() / 6000;
  for (int i = 0; i < clutter; ++i) {
    cv::circle(frame, {px(rng), py(rng)}, rad(rng), cv::Scalar(col(rng), col(rng), col(rng)), cv::FILLED);
    cv::line(frame, {px(rng), py(rng)}, {px(rng), py(rng)}, cv::Scalar(col(rng), col(rng), col(rng)), 1);
  }
  for (size_t i = 0; i < at.size(); ++i) {
    cv::Mat mask;
    const cv::Mat obj = drawObject(kinds.empty() ? 0 : kinds[i], &mask);
    const cv::Rect dst = cv::Rect(at[i], obj.size()) & cv::Rect(cv::Point(0, 0), size);
    obj(cv::Rect(dst.tl() - at[i], dst.size())).copyTo(frame(dst), mask(cv::Rect(dst.tl() - at[i], dst.size())));
  }
  cv::Mat noise(size, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(3));
  frame += noise;
  return frame;
}

std::string makeModel(const std::string& path, const std::vector<int>& kinds, const dtt::Params& params) {
  dtt::Model model;
  model.params = params;
  for (int kind : kinds) {
    cv::Mat mask;
    const cv::Mat img = drawObject(kind, &mask);
    const int id = model.addObject(kind == 0 ? "arrow" : "cross", "synthetic");
    dtt::TrainOptions opt;
    dtt::trainFromImage(model, id, img, mask, opt);
  }
  dtt::saveModel(model, path);
  return path;
}

GstBuffer* frameBuffer(const cv::Mat& bgr, GstVideoFormat format, GstVideoInfo* info_out) {
  GstVideoInfo info;
  gst_video_info_set_format(&info, format, static_cast<guint>(bgr.cols), static_cast<guint>(bgr.rows));
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&info), nullptr);
  GstVideoFrame f;
  gst_video_frame_map(&f, &info, buf, GST_MAP_WRITE);
  auto plane = [&](int p, int type, int w, int h) {
    return cv::Mat(h, w, type, GST_VIDEO_FRAME_PLANE_DATA(&f, p), GST_VIDEO_FRAME_PLANE_STRIDE(&f, p));
  };
  const int w = bgr.cols, h = bgr.rows;
  switch (format) {
    case GST_VIDEO_FORMAT_BGR: { cv::Mat d = plane(0, CV_8UC3, w, h); bgr.copyTo(d); break; }
    case GST_VIDEO_FORMAT_RGB: { cv::Mat d = plane(0, CV_8UC3, w, h); cv::cvtColor(bgr, d, cv::COLOR_BGR2RGB); break; }
    case GST_VIDEO_FORMAT_BGRx: { cv::Mat d = plane(0, CV_8UC4, w, h); cv::cvtColor(bgr, d, cv::COLOR_BGR2BGRA); break; }
    case GST_VIDEO_FORMAT_RGBx: { cv::Mat d = plane(0, CV_8UC4, w, h); cv::cvtColor(bgr, d, cv::COLOR_BGR2RGBA); break; }
    case GST_VIDEO_FORMAT_GRAY8: { cv::Mat d = plane(0, CV_8UC1, w, h); cv::cvtColor(bgr, d, cv::COLOR_BGR2GRAY); break; }
    case GST_VIDEO_FORMAT_I420:
    case GST_VIDEO_FORMAT_NV12: {
      // OpenCV converts even sizes only: convert the frame padded by its last row and column, whose
      // chroma planes are then exactly GStreamer's (ceil(w/2) x ceil(h/2)).
      const int w2 = w + (w & 1), h2 = h + (h & 1);
      cv::Mat even, yuv;
      cv::copyMakeBorder(bgr, even, 0, h2 - h, 0, w2 - w, cv::BORDER_REPLICATE);
      cv::cvtColor(even, yuv, cv::COLOR_BGR2YUV_I420);
      cv::Mat y = plane(0, CV_8UC1, w, h);
      yuv(cv::Rect(0, 0, w, h)).copyTo(y);
      const cv::Mat u(h2 / 2, w2 / 2, CV_8UC1, yuv.ptr<uint8_t>(h2));
      const cv::Mat v(h2 / 2, w2 / 2, CV_8UC1, yuv.ptr<uint8_t>(h2) + (w2 / 2) * (h2 / 2));
      if (format == GST_VIDEO_FORMAT_I420) {
        cv::Mat du = plane(1, CV_8UC1, w2 / 2, h2 / 2), dv = plane(2, CV_8UC1, w2 / 2, h2 / 2);
        u.copyTo(du);
        v.copyTo(dv);
      } else {
        cv::Mat uv = plane(1, CV_8UC2, w2 / 2, h2 / 2);
        cv::merge(std::vector<cv::Mat>{u, v}, uv);
      }
      break;
    }
    default:
      std::abort();
  }
  gst_video_frame_unmap(&f);
  if (info_out) *info_out = info;
  return buf;
}

cv::Mat bufferToBgr(GstBuffer* buf, const GstVideoInfo& info) {
  GstVideoFrame f;
  if (!gst_video_frame_map(&f, const_cast<GstVideoInfo*>(&info), buf, GST_MAP_READ)) return cv::Mat();
  const int w = GST_VIDEO_INFO_WIDTH(&info), h = GST_VIDEO_INFO_HEIGHT(&info);
  auto plane = [&](int p, int type, int pw, int ph) {
    return cv::Mat(ph, pw, type, GST_VIDEO_FRAME_PLANE_DATA(&f, p), GST_VIDEO_FRAME_PLANE_STRIDE(&f, p));
  };
  cv::Mat out;
  switch (GST_VIDEO_INFO_FORMAT(&info)) {
    case GST_VIDEO_FORMAT_BGR: plane(0, CV_8UC3, w, h).copyTo(out); break;
    case GST_VIDEO_FORMAT_RGB: cv::cvtColor(plane(0, CV_8UC3, w, h), out, cv::COLOR_RGB2BGR); break;
    case GST_VIDEO_FORMAT_BGRx: cv::cvtColor(plane(0, CV_8UC4, w, h), out, cv::COLOR_BGRA2BGR); break;
    case GST_VIDEO_FORMAT_RGBx: cv::cvtColor(plane(0, CV_8UC4, w, h), out, cv::COLOR_RGBA2BGR); break;
    case GST_VIDEO_FORMAT_GRAY8: cv::cvtColor(plane(0, CV_8UC1, w, h), out, cv::COLOR_GRAY2BGR); break;
    case GST_VIDEO_FORMAT_I420:
    case GST_VIDEO_FORMAT_NV12: {
      cv::Mat packed(h * 3 / 2, w, CV_8UC1);
      plane(0, CV_8UC1, w, h).copyTo(packed.rowRange(0, h));
      if (GST_VIDEO_INFO_FORMAT(&info) == GST_VIDEO_FORMAT_I420) {
        cv::Mat u = packed.rowRange(h, h + h / 4).reshape(1, h / 2), v = packed.rowRange(h + h / 4, h * 3 / 2).reshape(1, h / 2);
        plane(1, CV_8UC1, w / 2, h / 2).copyTo(u);
        plane(2, CV_8UC1, w / 2, h / 2).copyTo(v);
        cv::cvtColor(packed, out, cv::COLOR_YUV2BGR_I420);
      } else {
        cv::Mat uv = packed.rowRange(h, h * 3 / 2).reshape(2, h / 2);
        plane(1, CV_8UC2, w / 2, h / 2).copyTo(uv);
        cv::cvtColor(packed, out, cv::COLOR_YUV2BGR_NV12);
      }
      break;
    }
    default: break;
  }
  gst_video_frame_unmap(&f);
  return out;
}

std::string rawCaps(GstVideoFormat format, int width, int height, int fps) {
  return std::string("video/x-raw,format=") + gst_video_format_to_string(format) + ",width=" + std::to_string(width) +
         ",height=" + std::to_string(height) + ",framerate=" + std::to_string(fps) + "/1";
}

std::string runToEos(GstElement* pipeline, double timeout_s) {
  GstBus* bus = gst_element_get_bus(pipeline);
  GstMessage* msg = gst_bus_timed_pop_filtered(bus, static_cast<GstClockTime>(timeout_s * GST_SECOND),
                                               static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  gst_object_unref(bus);
  if (!msg) return "timeout";
  std::string result;
  if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* err = nullptr;
    gchar* dbg = nullptr;
    gst_message_parse_error(msg, &err, &dbg);
    result = std::string(err->message) + " | " + (dbg ? dbg : "");
    g_error_free(err);
    g_free(dbg);
    if (result.empty()) result = "error";
  }
  gst_message_unref(msg);
  return result;
}

GstElement* launch(const std::string& description) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(description.c_str(), &err);
  EXPECT_EQ(err, nullptr) << (err ? err->message : "") << "\n" << description;
  if (err) g_error_free(err);
  return p;
}

GstElement* byName(GstElement* bin, const char* name) { return gst_bin_get_by_name(GST_BIN(bin), name); }

int runChildPipeline(const std::string& description) {
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(description.c_str(), &err);
  if (err) {
    std::fprintf(stderr, "child pipeline: %s\n", err->message);
    g_error_free(err);
    if (pipe) gst_object_unref(pipe);
    return 1;
  }
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  const std::string result = runToEos(pipe, 3600);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  if (!result.empty()) std::fprintf(stderr, "child pipeline: %s\n", result.c_str());
  return result.empty() ? 0 : 1;
}

float iou(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? static_cast<float>(inter / uni) : 0.0f;
}

}  // namespace dtt::test
