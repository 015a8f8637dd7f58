// Shared helpers of the GStreamer tests: environment, synthetic objects and frames, models,
// and small pipeline utilities.
#pragma once

#include "dtt/model.hpp"

#include <gst/gst.h>
#include <gst/video/video.h>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace dtt::test {

// Points the registry at this build's plugin (a private registry per test binary), makes
// criticals fatal and initialises GStreamer. Aborts when the loaded dtt plugin is not ours.
void initGstForTests(int* argc, char*** argv, const char* binary_name);

// Folder for this binary's scratch files (created).
std::string scratchDir();

// The real data folder: $DTT_DATA or the build's default.
std::string dataDir();

// A synthetic object: `kind` 0 = an arrow with a hole, 1 = a cross with a notch. BGR on the
// given background value; `mask` gets the filled silhouette. Size about 80x70.
cv::Mat drawObject(int kind, cv::Mat* mask = nullptr, int background = 128);

// A cluttered BGR frame (deterministic from `seed`) with the objects pasted with their
// top-left corners at `at` (kind per position in `kinds`, default all 0).
cv::Mat makeFrame(cv::Size size, const std::vector<cv::Point>& at, unsigned seed,
                  const std::vector<int>& kinds = {});

// Box of an object of `kind` pasted with its top-left at `at` (the silhouette's bounds).
cv::Rect objectBox(int kind, cv::Point at);

// Trains a one-object model ("arrow" for kind 0, "cross" for kind 1) and saves it.
std::string makeModel(const std::string& path, const std::vector<int>& kinds = {0},
                      const dtt::Params& params = dtt::Params());

// A buffer holding `bgr` converted to `format` with the default strides of `info` (filled in).
GstBuffer* frameBuffer(const cv::Mat& bgr, GstVideoFormat format, GstVideoInfo* info = nullptr);

// BGR image of a mapped buffer in any of the test formats.
cv::Mat bufferToBgr(GstBuffer* buf, const GstVideoInfo& info);

// Caps string for raw video.
std::string rawCaps(GstVideoFormat format, int width, int height, int fps = 30);

// Waits for EOS or ERROR on the pipeline's bus; returns the error text ("" on EOS), "timeout"
// after `timeout_s`.
std::string runToEos(GstElement* pipeline, double timeout_s = 60);

float iou(const cv::Rect2d& a, const cv::Rect2d& b);

// gst_parse_launch with a test failure (naming the description) on a parse error.
GstElement* launch(const std::string& description);
// The element called `name` in `bin` (a new reference), or null.
GstElement* byName(GstElement* bin, const char* name);

// Runs a gst-launch description to EOS; 0 on EOS, 1 with the error on stderr otherwise.
int runChildPipeline(const std::string& description);

}  // namespace dtt::test
