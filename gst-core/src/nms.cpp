#include "dtt/nms.hpp"

#include <algorithm>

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

float iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  const double uni = static_cast<double>(a.area()) + b.area() - inter;
  return uni > 0 ? static_cast<float>(inter / uni) : 0.0f;
}

namespace {

// Largest-wins also catches a small box lying inside a large one, which IoU alone misses:
// there the overlap is the intersection over the smaller box.
float overlap(const cv::Rect& a, const cv::Rect& b, NmsMode mode) {
  if (mode != NmsMode::LargestWins) return iou(a, b);
  const double small = std::min(a.area(), b.area());
  return small > 0 ? static_cast<float>((a & b).area() / small) : 0.0f;
}

}  // namespace

std::vector<size_t> nmsKeep(const std::vector<Match>& m, const NmsOptions& o) {
  std::vector<size_t> order(m.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto byScore = [&](size_t a, size_t b) {
    if (m[a].score != m[b].score) return m[a].score > m[b].score;
    return m[a].template_id < m[b].template_id;
  };
  if (o.mode == NmsMode::LargestWins)
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      if (m[a].box.area() != m[b].box.area()) return m[a].box.area() > m[b].box.area();
      return byScore(a, b);
    });
  else
    std::stable_sort(order.begin(), order.end(), byScore);
  const size_t cap = o.max_detections > 0 ? static_cast<size_t>(o.max_detections) : order.size();
  std::vector<size_t> kept;
  for (size_t c : order) {
    if (kept.size() == cap) break;
    bool suppressed = false;
    for (size_t k : kept) {
      if (o.mode == NmsMode::PerObject && m[k].object_id != m[c].object_id) continue;
      if (overlap(m[k].box, m[c].box, o.mode) > o.iou) { suppressed = true; break; }
    }
    if (!suppressed) kept.push_back(c);
  }
  return kept;
}

std::vector<Match> nms(const std::vector<Match>& matches, const NmsOptions& options) {
  std::vector<Match> kept;
  for (size_t i : nmsKeep(matches, options)) kept.push_back(matches[i]);
  return kept;
}

}  // namespace dtt
