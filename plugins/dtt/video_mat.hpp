// cv::Mat views of mapped GstVideoFrames: the pixels the engine analyses, and a canvas that
// draws in BGR colours on any of the supported layouts, respecting strides.
#pragma once

#include <gst/video/video.h>
#include <opencv2/core.hpp>

#include <functional>
#include <vector>

// A video frame mapped for as long as this object lives. ok() is false when mapping failed.
class DttMappedFrame {
 public:
  DttMappedFrame(const GstVideoInfo* info, GstBuffer* buffer, GstMapFlags flags)
      : ok_(gst_video_frame_map(&frame_, const_cast<GstVideoInfo*>(info), buffer, flags)) {}
  ~DttMappedFrame() {
    if (ok_) gst_video_frame_unmap(&frame_);
  }
  DttMappedFrame(const DttMappedFrame&) = delete;
  DttMappedFrame& operator=(const DttMappedFrame&) = delete;
  bool ok() const { return ok_; }
  GstVideoFrame& frame() { return frame_; }

 private:
  GstVideoFrame frame_;
  bool ok_;
};

// Caps formats dttgradient and dttmatch analyse.
#define DTT_ANALYSIS_FORMATS "{ GRAY8, BGR, BGRx, RGB, RGBx, I420, NV12 }"
// Caps formats dttoverlay draws on.
#define DTT_DRAW_FORMATS "{ BGR, BGRx, RGB, RGBx, I420, NV12 }"

// An 8-bit GRAY or 3-channel image of the frame for dtt::buildPyramid. A view on the frame's
// memory (no copy) for GRAY8, BGR, RGB and the luma plane of I420/NV12; a converted copy for
// the 4-byte formats. Channel order does not matter to the gradients (largest channel wins).
cv::Mat dttAnalysisImage(const GstVideoFrame& frame);
// The frame as 8-bit BGR for the colour check (a converted copy, except for BGR itself), any size;
// empty for GRAY8, which carries no colour.
cv::Mat dttColorImage(const GstVideoFrame& frame);

// Plane views of a frame with the colour each plane needs, so one drawing call paints all of
// them. `scale` maps full-resolution coordinates into the plane (0.5 for subsampled chroma).
class DttCanvas {
 public:
  explicit DttCanvas(GstVideoFrame& frame);
  using DrawFn = std::function<void(cv::Mat& plane, double scale, const cv::Scalar& colour)>;
  // Calls `fn` on each plane with `bgr` turned into that plane's values.
  void draw(const cv::Scalar& bgr, const DrawFn& fn);
  // Replaces the picture with a BGR image of the same size.
  void blit(const cv::Mat& bgr);
  bool valid() const { return !planes_.empty(); }

 private:
  struct Plane {
    cv::Mat mat;
    double scale;
    int kind;  // 0 packed colour, 1 luma, 2 U, 3 V, 4 interleaved UV
  };
  GstVideoFormat format_;
  std::vector<Plane> planes_;
  cv::Scalar planeColour(const Plane& p, const cv::Scalar& bgr) const;
};
