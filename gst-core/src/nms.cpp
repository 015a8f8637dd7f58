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

std::vector<Match> nms(std::vector<Match> m, float iou_threshold, NmsMode mode) {
  auto byScore = [](const Match& a, const Match& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.template_id < b.template_id;
  };
  if (mode == NmsMode::LargestWins)
    std::stable_sort(m.begin(), m.end(), [&](const Match& a, const Match& b) {
      if (a.box.area() != b.box.area()) return a.box.area() > b.box.area();
      return byScore(a, b);
    });
  else
    std::stable_sort(m.begin(), m.end(), byScore);
  std::vector<Match> kept;
  for (const Match& c : m) {
    bool suppressed = false;
    for (const Match& k : kept) {
      if (mode == NmsMode::PerObject && k.object_id != c.object_id) continue;
      if (overlap(k.box, c.box, mode) > iou_threshold) { suppressed = true; break; }
    }
    if (!suppressed) kept.push_back(c);
  }
  return kept;
}

}  // namespace dtt
