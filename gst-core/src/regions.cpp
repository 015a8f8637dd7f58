#include "dtt/regions.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace dtt {

cv::Rect2d Region::box() const {
  if (polygon.empty()) return {};
  float x0 = polygon[0].x, x1 = x0, y0 = polygon[0].y, y1 = y0;
  for (const cv::Point2f& p : polygon) {
    x0 = std::min(x0, p.x); x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y); y1 = std::max(y1, p.y);
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

cv::Mat Region::mask(cv::Size size) const {
  cv::Mat m = cv::Mat::zeros(size, CV_8U);
  if (polygon.empty()) return m;
  std::vector<cv::Point> pts;
  // Fixed point (4 fractional bits) keeps sub-pixel corners.
  for (const cv::Point2f& p : polygon)
    pts.emplace_back(static_cast<int>(std::lround(std::clamp(p.x, -1e5f, 1e5f) * 16)),
                     static_cast<int>(std::lround(std::clamp(p.y, -1e5f, 1e5f) * 16)));
  cv::fillPoly(m, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255), cv::LINE_8, 4);
  return m;
}

Region Region::fromRect(const cv::Rect2d& r) {
  Region g;
  const float x0 = static_cast<float>(r.x), y0 = static_cast<float>(r.y);
  const float x1 = static_cast<float>(r.x + r.width), y1 = static_cast<float>(r.y + r.height);
  g.polygon = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  return g;
}

Region parseRegion(const std::string& line_in, const std::string& where) {
  std::string s = line_in;
  if (!s.empty() && s.back() == '\r') s.pop_back();
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    errno = 0;
    const double d = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') throw RegionError(where + ": \"" + tok + "\" is not a number");
    v.push_back(d);
  }
  const bool rect = v.size() == 4, polygon = v.size() >= 6 && v.size() % 2 == 0;
  if (!rect && !polygon)
    throw RegionError(where + ": expected 4 numbers (x,y,w,h) or a polygon (x1,y1,...,x4,y4), got " +
                      std::to_string(v.size()));
  Region g;
  // VOT marks frames without the target with NaN or zeros.
  if (std::any_of(v.begin(), v.end(), [](double d) { return !std::isfinite(d) || std::fabs(d) > 1e7; })) return g;
  if (rect) {
    if (v[2] <= 0 || v[3] <= 0) return g;
    return Region::fromRect({v[0], v[1], v[2], v[3]});
  }
  for (size_t k = 0; k < v.size(); k += 2) g.polygon.emplace_back(static_cast<float>(v[k]), static_cast<float>(v[k + 1]));
  const cv::Rect2d b = g.box();
  if (b.width <= 0 || b.height <= 0) g.polygon.clear();
  return g;
}

std::vector<Region> loadRegions(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw RegionError(path + ": " + (errno ? std::strerror(errno) : "cannot open"));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(f, line)) lines.push_back(line);
  if (f.bad()) throw RegionError(path + ": read error");
  while (!lines.empty() && lines.back().find_first_not_of(" \t\r") == std::string::npos) lines.pop_back();
  if (lines.empty()) throw RegionError(path + ": no regions (the file is empty)");
  std::vector<Region> out;
  out.reserve(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) out.push_back(parseRegion(lines[i], path + ":" + std::to_string(i + 1)));
  return out;
}

bool parseRect(const std::string& text, cv::Rect& rect) {
  std::string s = text;
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  long long v[4];
  for (long long& x : v)
    if (!(in >> x)) return false;
  std::string rest;
  if (in >> rest) return false;
  if (v[0] < 0 || v[1] < 0 || v[2] <= 0 || v[3] <= 0 || v[0] + v[2] > (1 << 20) || v[1] + v[3] > (1 << 20)) return false;
  rect = cv::Rect(static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]), static_cast<int>(v[3]));
  return true;
}

}  // namespace dtt
