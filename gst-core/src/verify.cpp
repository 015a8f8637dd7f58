#include "dtt/verify.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dtt {

void validateVerifyOptions(const VerifyOptions& o) {
  if (!(std::isfinite(o.weight) && o.weight >= 0 && o.weight <= 100))
    throw std::invalid_argument("verification: the weight must lie in 0..100, not " + std::to_string(o.weight));
  if (!(o.floor > 0 && o.floor <= 1))
    throw std::invalid_argument("verification: the probability floor must lie in (0, 1], not " + std::to_string(o.floor));
  if (!(o.threshold >= 0 && o.threshold <= 100))
    throw std::invalid_argument("verification: the threshold must lie in 0..100, not " + std::to_string(o.threshold));
}

std::vector<Match> verifyByRanking(const std::vector<Match>& matches, const Model& model, const Ranker& ranker,
                                   const cv::Mat& image, const VerifyOptions& o, VerifyStats* stats) {
  validateVerifyOptions(o);
  if (image.empty()) throw std::invalid_argument("verification: empty frame");
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::string>& known = ranker.description().objects;
  std::vector<Match> out = matches;
  std::vector<size_t> seen;  // indices of `out` the network scores
  std::vector<cv::Rect2d> boxes;
  VerifyStats st;
  for (size_t i = 0; i < out.size(); ++i) {
    const Match& m = out[i];
    const bool named = m.object_id >= 0 && static_cast<size_t>(m.object_id) < model.objects.size();
    if (!named || std::find(known.begin(), known.end(), model.objects[static_cast<size_t>(m.object_id)].name) ==
                      known.end() || m.box.area() <= 0) {
      ++st.unknown;
      continue;
    }
    seen.push_back(i);
    boxes.emplace_back(m.box);
  }
  if (!boxes.empty()) {
    // Every object the ranker knows competes in the softmax, as when it ranks a region.
    const auto scores = ranker.rank(image, boxes);
    for (size_t k = 0; k < seen.size(); ++k) {
      Match& m = out[seen[k]];
      const std::string& name = model.objects[static_cast<size_t>(m.object_id)].name;
      double p = 0;
      for (const ObjectScore& s : scores[k])
        if (s.object == name) p = s.score;
      m.score = static_cast<float>(m.score + o.weight * std::log(std::max(p, o.floor)));
    }
  }
  st.crops = static_cast<int>(boxes.size());
  if (o.threshold > 0) {
    const size_t before = out.size();
    out.erase(std::remove_if(out.begin(), out.end(), [&](const Match& m) { return m.score < o.threshold; }), out.end());
    st.dropped = static_cast<int>(before - out.size());
  }
  std::stable_sort(out.begin(), out.end(), [](const Match& a, const Match& b) { return a.score > b.score; });
  st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return out;
}

}  // namespace dtt
