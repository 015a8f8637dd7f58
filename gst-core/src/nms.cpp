#include "dtt/nms.hpp"

#include "dtt/model.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <map>
#include <optional>

namespace dtt {

bool parseNmsMode(const std::string& s, NmsMode& mode) {
  if (s == "per-object") mode = NmsMode::PerObject;
  else if (s == "across-objects") mode = NmsMode::AcrossObjects;
  else if (s == "largest-wins") mode = NmsMode::LargestWins;
  else return false;
  return true;
}

const char* nmsModeName(NmsMode mode) {
  switch (mode) {
    case NmsMode::PerObject: return "per-object";
    case NmsMode::AcrossObjects: return "across-objects";
    default: return "largest-wins";
  }
}

bool parseNmsOverlap(const std::string& s, NmsOverlap& overlap) {
  if (s == "box") overlap = NmsOverlap::Box;
  else if (s == "rbox") overlap = NmsOverlap::RotatedBox;
  else if (s == "mask") overlap = NmsOverlap::Mask;
  else return false;
  return true;
}

const char* nmsOverlapName(NmsOverlap overlap) {
  switch (overlap) {
    case NmsOverlap::RotatedBox: return "rbox";
    case NmsOverlap::Mask: return "mask";
    default: return "box";
  }
}

float iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  const double uni = static_cast<double>(a.area()) + b.area() - inter;
  return uni > 0 ? static_cast<float>(inter / uni) : 0.0f;
}

namespace {

double rotatedIntersection(const cv::RotatedRect& a, const cv::RotatedRect& b) {
  std::vector<cv::Point2f> poly;
  if (cv::rotatedRectangleIntersection(a, b, poly) == cv::INTERSECT_NONE || poly.size() < 3) return 0;
  std::vector<cv::Point2f> hull;
  cv::convexHull(poly, hull);
  return cv::contourArea(hull);
}

// One detection's region: its area and, for masks, its raster in its own bounding box.
struct Region {
  double area = 0;
  cv::Rect bounds;
  cv::Mat mask;  // CV_8U 0/1, bounds-sized (Mask only)
};

constexpr int kShift = 4;  // fillPoly's fractional bits: outlines are placed to 1/16 px

Region maskRegion(const std::vector<cv::Point2f>& outline) {
  Region r;
  if (outline.size() < 3) return r;
  r.bounds = cv::boundingRect(outline) + cv::Size(1, 1);
  if (r.bounds.area() <= 0 || r.bounds.area() > 64 * 1024 * 1024) return r;
  r.mask = cv::Mat::zeros(r.bounds.size(), CV_8U);
  std::vector<cv::Point> pts;
  for (const cv::Point2f& p : outline)
    pts.emplace_back(cvRound((p.x - r.bounds.x) * (1 << kShift)), cvRound((p.y - r.bounds.y) * (1 << kShift)));
  cv::fillPoly(r.mask, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(1), cv::LINE_8, kShift);
  r.area = cv::countNonZero(r.mask);
  return r;
}

std::vector<cv::Point2f> rboxOutline(const cv::RotatedRect& r) {
  std::vector<cv::Point2f> p(4);
  r.points(p.data());
  return p;
}

// Overlap of a and b: IoU, or for LargestWins the intersection over the smaller (it also catches
// a small detection lying inside a large one, which IoU alone misses).
class Overlaps {
 public:
  Overlaps(const std::vector<Match>& m, const NmsOptions& o, const Model* model)
      : m_(m), o_(o), model_(model), regions_(m.size()) {}

  float operator()(size_t a, size_t b) {
    double inter, area_a, area_b;
    if (o_.overlap == NmsOverlap::Box) {
      inter = (m_[a].box & m_[b].box).area();
      area_a = m_[a].box.area();
      area_b = m_[b].box.area();
    } else if (o_.overlap == NmsOverlap::RotatedBox || !model_) {
      inter = rotatedIntersection(m_[a].rbox, m_[b].rbox);
      area_a = m_[a].rbox.size.area();
      area_b = m_[b].rbox.size.area();
    } else {
      const Region& ra = region(a);
      const Region& rb = region(b);
      const cv::Rect r = ra.bounds & rb.bounds;
      if (r.area() <= 0 || ra.mask.empty() || rb.mask.empty()) {
        inter = 0;
      } else {
        cv::Mat both;
        cv::bitwise_and(ra.mask(r - ra.bounds.tl()), rb.mask(r - rb.bounds.tl()), both);
        inter = cv::countNonZero(both);
      }
      area_a = ra.area;
      area_b = rb.area;
    }
    if (o_.mode == NmsMode::LargestWins) {
      const double small = std::min(area_a, area_b);
      return small > 0 ? static_cast<float>(inter / small) : 0.0f;
    }
    const double uni = area_a + area_b - inter;
    return uni > 0 ? static_cast<float>(inter / uni) : 0.0f;
  }

  double area(size_t i) {
    if (o_.overlap == NmsOverlap::Box) return m_[i].box.area();
    if (o_.overlap == NmsOverlap::RotatedBox || !model_) return m_[i].rbox.size.area();
    return region(i).area;
  }

 private:
  const Region& region(size_t i) {
    if (!regions_[i]) {
      std::vector<cv::Point2f> outline = matchContour(*model_, m_[i]);
      const Match& mi = m_[i];
      const bool has_shape = mi.placed && mi.template_id >= 0 &&
                             mi.template_id < static_cast<int>(model_->templates.size()) &&
                             model_->templates[mi.template_id].shape_id >= 0;
      regions_[i] = maskRegion(has_shape ? outline : rboxOutline(mi.rbox));
    }
    return *regions_[i];
  }

  const std::vector<Match>& m_;
  const NmsOptions& o_;
  const Model* model_;
  std::vector<std::optional<Region>> regions_;
};

}  // namespace

float rotatedIou(const cv::RotatedRect& a, const cv::RotatedRect& b) {
  const double inter = rotatedIntersection(a, b);
  const double uni = static_cast<double>(a.size.area()) + b.size.area() - inter;
  return uni > 0 ? static_cast<float>(inter / uni) : 0.0f;
}

std::vector<size_t> nmsKeep(const std::vector<Match>& m, const NmsOptions& o, const Model* model) {
  std::vector<size_t> order(m.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  Overlaps overlap(m, o, model);
  auto byScore = [&](size_t a, size_t b) {
    if (m[a].score != m[b].score) return m[a].score > m[b].score;
    return m[a].template_id < m[b].template_id;
  };
  if (o.mode == NmsMode::LargestWins) {
    std::vector<double> area(m.size());
    for (size_t i = 0; i < m.size(); ++i) area[i] = overlap.area(i);
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      if (area[a] != area[b]) return area[a] > area[b];
      return byScore(a, b);
    });
  } else {
    std::stable_sort(order.begin(), order.end(), byScore);
  }
  const size_t cap = o.max_detections > 0 ? static_cast<size_t>(o.max_detections) : order.size();
  std::vector<size_t> kept;
  std::vector<size_t> survivors;  // every NMS survivor, capped per object or not: they all suppress
  std::map<int, int> per_object;
  for (size_t c : order) {
    if (kept.size() == cap) break;
    bool suppressed = false;
    for (size_t k : survivors) {
      if (o.mode == NmsMode::PerObject && m[k].object_id != m[c].object_id) continue;
      // Cheap reject first: regions that cannot meet.
      if (o.overlap != NmsOverlap::Box && (m[k].rbox.boundingRect() & m[c].rbox.boundingRect()).area() == 0 &&
          (m[k].box & m[c].box).area() == 0)
        continue;
      if (overlap(k, c) > o.iou) { suppressed = true; break; }
    }
    if (suppressed) continue;
    survivors.push_back(c);
    if (o.max_per_object <= 0 || per_object[m[c].object_id]++ < o.max_per_object) kept.push_back(c);
  }
  return kept;
}

std::vector<Match> nms(const std::vector<Match>& matches, const NmsOptions& options, const Model* model) {
  std::vector<Match> kept;
  for (size_t i : nmsKeep(matches, options, model)) kept.push_back(matches[i]);
  return kept;
}

}  // namespace dtt
