// Where an object is in each frame of a recorded clip: a regions file, one line a frame, either
// "x,y,w,h" or a polygon "x1,y1,x2,y2,..." (VOT's 8-number rotated boxes). Commas, spaces or
// tabs separate the numbers. A line of NaNs, of zeros or with no area says the object is not in
// that frame. dttlearn region-source=file reads it; dtt-eval reads VOT ground truth through it.
#pragma once

#include <opencv2/core.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace dtt {

struct Region {
  std::vector<cv::Point2f> polygon;  // empty: the object is not in the frame
  bool present() const { return !polygon.empty(); }
  // The polygon's axis-aligned bounds.
  cv::Rect2d box() const;
  // The filled polygon as an 8-bit mask of `size` (0/255), clipped to it.
  cv::Mat mask(cv::Size size) const;
  static Region fromRect(const cv::Rect2d& r);
};

// Thrown by the readers; what() is "<file>:<line>: what is wrong".
class RegionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One line (`where` names it in errors). Throws RegionError on anything but 4 numbers or an even
// count of at least 6.
Region parseRegion(const std::string& line, const std::string& where);
// Every line of the file, blank lines at the end dropped. Throws RegionError naming the file.
std::vector<Region> loadRegions(const std::string& path);
// "x,y,w,h" with w, h > 0 (a property value); false on anything else.
bool parseRect(const std::string& text, cv::Rect& rect);

}  // namespace dtt
