#include "video_mat.hpp"

#include <opencv2/imgproc.hpp>

#include <cstring>

namespace {

cv::Mat planeMat(const GstVideoFrame& f, int plane, int type) {
  const int w = static_cast<int>(GST_VIDEO_FRAME_COMP_WIDTH(&f, plane == 0 ? 0 : 1));
  const int h = static_cast<int>(GST_VIDEO_FRAME_COMP_HEIGHT(&f, plane == 0 ? 0 : 1));
  return cv::Mat(h, w, type, GST_VIDEO_FRAME_PLANE_DATA(&f, plane),
                 static_cast<size_t>(GST_VIDEO_FRAME_PLANE_STRIDE(&f, plane)));
}

// BT.601 limited range, as videoconvert uses for SD and most of our tests.
cv::Vec3d bgrToYuv(const cv::Scalar& c) {
  const double b = c[0], g = c[1], r = c[2];
  return {16 + 0.257 * r + 0.504 * g + 0.098 * b, 128 - 0.148 * r - 0.291 * g + 0.439 * b,
          128 + 0.439 * r - 0.368 * g - 0.071 * b};
}

}  // namespace

cv::Mat dttAnalysisImage(const GstVideoFrame& f) {
  const int w = GST_VIDEO_FRAME_WIDTH(&f), h = GST_VIDEO_FRAME_HEIGHT(&f);
  void* data = GST_VIDEO_FRAME_PLANE_DATA(&f, 0);
  const size_t stride = static_cast<size_t>(GST_VIDEO_FRAME_PLANE_STRIDE(&f, 0));
  switch (GST_VIDEO_FRAME_FORMAT(&f)) {
    case GST_VIDEO_FORMAT_GRAY8:
    case GST_VIDEO_FORMAT_I420:
    case GST_VIDEO_FORMAT_NV12:
      return cv::Mat(h, w, CV_8UC1, data, stride);
    case GST_VIDEO_FORMAT_BGR:
    case GST_VIDEO_FORMAT_RGB:
      return cv::Mat(h, w, CV_8UC3, data, stride);
    case GST_VIDEO_FORMAT_BGRx:
    case GST_VIDEO_FORMAT_RGBx: {
      cv::Mat out;
      cv::cvtColor(cv::Mat(h, w, CV_8UC4, data, stride), out, cv::COLOR_BGRA2BGR);
      return out;
    }
    default:
      return cv::Mat();
  }
}

cv::Mat dttColorImage(const GstVideoFrame& f) {
  const int w = GST_VIDEO_FRAME_WIDTH(&f), h = GST_VIDEO_FRAME_HEIGHT(&f);
  cv::Mat out;
  switch (GST_VIDEO_FRAME_FORMAT(&f)) {
    case GST_VIDEO_FORMAT_BGR: return planeMat(f, 0, CV_8UC3);
    case GST_VIDEO_FORMAT_RGB: cv::cvtColor(planeMat(f, 0, CV_8UC3), out, cv::COLOR_RGB2BGR); return out;
    case GST_VIDEO_FORMAT_BGRx: cv::cvtColor(planeMat(f, 0, CV_8UC4), out, cv::COLOR_BGRA2BGR); return out;
    case GST_VIDEO_FORMAT_RGBx: cv::cvtColor(planeMat(f, 0, CV_8UC4), out, cv::COLOR_RGBA2BGR); return out;
    case GST_VIDEO_FORMAT_I420:
    case GST_VIDEO_FORMAT_NV12: {
      // OpenCV wants the planes in one block of even size: luma rows, then the chroma rows. An odd
      // width or height is padded by repeating the last luma column or row; the chroma planes
      // already cover it (GStreamer rounds their sizes up), so every real pixel keeps its colour.
      const bool i420 = GST_VIDEO_FRAME_FORMAT(&f) == GST_VIDEO_FORMAT_I420;
      const int w2 = w + (w & 1), h2 = h + (h & 1);
      cv::Mat packed(h2 + h2 / 2, w2, CV_8UC1);
      cv::Mat luma = packed.rowRange(0, h2);
      planeMat(f, 0, CV_8UC1).copyTo(luma(cv::Rect(0, 0, w, h)));
      if (w2 > w) luma(cv::Rect(w - 1, 0, 1, h)).copyTo(luma(cv::Rect(w, 0, 1, h)));
      if (h2 > h) luma.row(h - 1).copyTo(luma.row(h));
      uint8_t* dst = packed.ptr<uint8_t>(h2);
      if (i420) {
        // U then V, each (w2/2) x (h2/2), laid row after row into the w2-wide block.
        const cv::Mat u = planeMat(f, 1, CV_8UC1), v = planeMat(f, 2, CV_8UC1);
        for (int y = 0; y < h2 / 2; ++y, dst += w2 / 2) std::memcpy(dst, u.ptr<uint8_t>(y), w2 / 2);
        for (int y = 0; y < h2 / 2; ++y, dst += w2 / 2) std::memcpy(dst, v.ptr<uint8_t>(y), w2 / 2);
      } else {
        const cv::Mat uv(h2 / 2, w2, CV_8UC1, GST_VIDEO_FRAME_PLANE_DATA(&f, 1),
                         static_cast<size_t>(GST_VIDEO_FRAME_PLANE_STRIDE(&f, 1)));
        for (int y = 0; y < h2 / 2; ++y, dst += w2) std::memcpy(dst, uv.ptr<uint8_t>(y), w2);
      }
      cv::cvtColor(packed, out, i420 ? cv::COLOR_YUV2BGR_I420 : cv::COLOR_YUV2BGR_NV12);
      return w2 == w && h2 == h ? out : out(cv::Rect(0, 0, w, h)).clone();
    }
    default:
      return cv::Mat();
  }
}

DttCanvas::DttCanvas(GstVideoFrame& f) : format_(GST_VIDEO_FRAME_FORMAT(&f)) {
  switch (format_) {
    case GST_VIDEO_FORMAT_BGR:
    case GST_VIDEO_FORMAT_RGB:
      planes_.push_back({planeMat(f, 0, CV_8UC3), 1.0, 0});
      break;
    case GST_VIDEO_FORMAT_BGRx:
    case GST_VIDEO_FORMAT_RGBx:
      planes_.push_back({planeMat(f, 0, CV_8UC4), 1.0, 0});
      break;
    case GST_VIDEO_FORMAT_GRAY8:
      planes_.push_back({planeMat(f, 0, CV_8UC1), 1.0, 1});
      break;
    case GST_VIDEO_FORMAT_I420:
      planes_.push_back({planeMat(f, 0, CV_8UC1), 1.0, 1});
      planes_.push_back({planeMat(f, 1, CV_8UC1), 0.5, 2});
      planes_.push_back({planeMat(f, 2, CV_8UC1), 0.5, 3});
      break;
    case GST_VIDEO_FORMAT_NV12:
      planes_.push_back({planeMat(f, 0, CV_8UC1), 1.0, 1});
      planes_.push_back({planeMat(f, 1, CV_8UC2), 0.5, 4});
      break;
    default:
      break;
  }
}

cv::Scalar DttCanvas::planeColour(const Plane& p, const cv::Scalar& bgr) const {
  const bool rgb = format_ == GST_VIDEO_FORMAT_RGB || format_ == GST_VIDEO_FORMAT_RGBx;
  const cv::Vec3d yuv = bgrToYuv(bgr);
  switch (p.kind) {
    case 0: return rgb ? cv::Scalar(bgr[2], bgr[1], bgr[0], 255) : cv::Scalar(bgr[0], bgr[1], bgr[2], 255);
    case 1: return cv::Scalar(format_ == GST_VIDEO_FORMAT_GRAY8 ? 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2]
                                                                 : yuv[0]);
    case 2: return cv::Scalar(yuv[1]);
    case 3: return cv::Scalar(yuv[2]);
    default: return cv::Scalar(yuv[1], yuv[2]);
  }
}

void DttCanvas::draw(const cv::Scalar& bgr, const DrawFn& fn) {
  for (Plane& p : planes_) fn(p.mat, p.scale, planeColour(p, bgr));
}

void DttCanvas::blit(const cv::Mat& bgr) {
  if (planes_.empty()) return;
  const bool rgb = format_ == GST_VIDEO_FORMAT_RGB || format_ == GST_VIDEO_FORMAT_RGBx;
  switch (format_) {
    case GST_VIDEO_FORMAT_BGR:
    case GST_VIDEO_FORMAT_RGB:
      if (rgb) cv::cvtColor(bgr, planes_[0].mat, cv::COLOR_BGR2RGB);
      else bgr.copyTo(planes_[0].mat);
      return;
    case GST_VIDEO_FORMAT_BGRx:
    case GST_VIDEO_FORMAT_RGBx:
      cv::cvtColor(bgr, planes_[0].mat, rgb ? cv::COLOR_BGR2RGBA : cv::COLOR_BGR2BGRA);
      return;
    case GST_VIDEO_FORMAT_GRAY8:
      cv::cvtColor(bgr, planes_[0].mat, cv::COLOR_BGR2GRAY);
      return;
    default:
      break;
  }
  // YUV: per-pixel luma, chroma from 2x2 averages.
  cv::Mat yuv;
  cv::cvtColor(bgr, yuv, cv::COLOR_BGR2YCrCb);
  std::vector<cv::Mat> ch;
  cv::split(yuv, ch);
  ch[0].convertTo(planes_[0].mat, CV_8U, 219.0 / 255.0, 16);
  cv::Mat cr, cb;
  const cv::Size half = planes_[1].mat.size();
  cv::resize(ch[1], cr, half, 0, 0, cv::INTER_AREA);
  cv::resize(ch[2], cb, half, 0, 0, cv::INTER_AREA);
  cr.convertTo(cr, CV_8U, 224.0 / 255.0, 128 - 128 * 224.0 / 255.0);
  cb.convertTo(cb, CV_8U, 224.0 / 255.0, 128 - 128 * 224.0 / 255.0);
  if (format_ == GST_VIDEO_FORMAT_I420) {
    cb.copyTo(planes_[1].mat);
    cr.copyTo(planes_[2].mat);
  } else {
    cv::Mat uv;
    cv::merge(std::vector<cv::Mat>{cb, cr}, uv);
    uv.copyTo(planes_[1].mat);
  }
}
