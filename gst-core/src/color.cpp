#include "dtt/color.hpp"

#include "dtt/gradient.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

// Below this saturation (of 255) or value the hue is too unstable to compare.
constexpr int kMinSaturation = 64;
constexpr int kMinValue = 40;

// The hue sector's bit of each full-range hue (0..255).
const cv::Mat& hueBits() {
  static const cv::Mat lut = [] {
    cv::Mat m(1, 256, CV_8U);
    for (int h = 0; h < 256; ++h) m.at<uint8_t>(h) = static_cast<uint8_t>(1u << (h * kHueSectors >> 8));
    return m;
  }();
  return lut;
}

// Class bits of every pixel of an 8-bit BGR image (OpenCV's full-range HSV: H in 0..255): the
// hue's sector bit, or kAchromatic where saturation or value is too low. Plane by plane with
// OpenCV's vectorised calls: the per-pixel loop over interleaved HSV cost 0.66 ms a VGA frame,
// as much as the conversion itself.
cv::Mat classes(const cv::Mat& bgr) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV_FULL);
  cv::Mat planes[3];
  cv::split(hsv, planes);
  cv::Mat out;
  cv::LUT(planes[0], hueBits(), out);
  cv::Mat gray;
  cv::bitwise_or(planes[1] < kMinSaturation, planes[2] < kMinValue, gray);
  out.setTo(kAchromatic, gray);
  return out;
}

}  // namespace

uint8_t colorClass(const cv::Vec3b& bgr) {
  const cv::Mat px(1, 1, CV_8UC3, cv::Scalar(bgr[0], bgr[1], bgr[2]));
  return classes(px).at<uint8_t>(0, 0);
}

uint8_t acceptedClasses(uint8_t c) {
  if (c == kAchromatic || c == 0) return kAchromatic;
  const unsigned hues = (1u << kHueSectors) - 1;
  const unsigned v = c & hues;
  const unsigned left = ((v << 1) | (v >> (kHueSectors - 1))) & hues;
  const unsigned right = ((v >> 1) | (v << (kHueSectors - 1))) & hues;
  return static_cast<uint8_t>(v | left | right);
}

cv::Mat colorMap(const cv::Mat& bgr, int size) {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw std::invalid_argument("colour map: image must be 8-bit BGR");
  cv::Mat out;
  spread(classes(bgr), std::max(1, size), out);
  return out;
}

std::vector<ColorSample> sampleColors(const cv::Mat& bgr, const cv::Mat& mask, cv::Point origin, int count) {
  std::vector<ColorSample> out;
  if (bgr.empty() || bgr.type() != CV_8UC3 || mask.size() != bgr.size() || count <= 0) return out;
  cv::Mat inner;
  cv::erode(mask > 0, inner, cv::Mat(), cv::Point(-1, -1), 3);
  const int area = cv::countNonZero(inner);
  if (area == 0) return out;
  const cv::Rect box = cv::boundingRect(inner);
  const cv::Mat cls = classes(bgr);
  // The grid step grows until at most `count` grid points fall inside.
  for (int step = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(area) / count)));; ++step) {
    out.clear();
    for (int y = box.y + step / 2; y < box.br().y; y += step)
      for (int x = box.x + step / 2; x < box.br().x; x += step)
        if (inner.at<uint8_t>(y, x))
          out.push_back({static_cast<int16_t>(x - origin.x), static_cast<int16_t>(y - origin.y), cls.at<uint8_t>(y, x)});
    if (static_cast<int>(out.size()) <= count) return out;
  }
}

float colorAgreement(const Template& t, const cv::Mat& map, int x, int y) {
  if (t.colors.empty()) return 1.0f;
  int agree = 0;
  for (const ColorSample& s : t.colors) {
    const int px = x + s.x, py = y + s.y;
    if (px < 0 || py < 0 || px >= map.cols || py >= map.rows) continue;
    agree += (map.at<uint8_t>(py, px) & acceptedClasses(s.color)) != 0;
  }
  return static_cast<float>(agree) / static_cast<float>(t.colors.size());
}

void colorCheck(std::vector<Match>& matches, const Model& model, const cv::Mat& map, float min_agreement) {
  if (map.type() != CV_8U) throw std::invalid_argument("colour check: the map must be CV_8U (see colorMap)");
  matches.erase(std::remove_if(matches.begin(), matches.end(),
                               [&](const Match& m) {
                                 if (m.template_id < 0 || m.template_id >= static_cast<int>(model.templates.size()))
                                   return false;
                                 return colorAgreement(model.templates[m.template_id], map, m.x, m.y) < min_agreement;
                               }),
                matches.end());
}

}  // namespace dtt
