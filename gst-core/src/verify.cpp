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

std::vector<float> verifiedScores(const std::vector<std::string>& objects, const std::vector<cv::Rect2d>& boxes,
                                  const std::vector<float>& scores, const Ranker& ranker, const cv::Mat& image,
                                  const VerifyOptions& o, VerifyStats* stats) {
  validateVerifyOptions(o);
  if (objects.size() != boxes.size() || boxes.size() != scores.size())
    throw std::invalid_argument("verification: as many objects, boxes and scores are needed");
  if (image.empty()) throw std::invalid_argument("verification: empty frame");
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::string>& known = ranker.description().objects;
  std::vector<float> out = scores;
  std::vector<size_t> seen;  // the detections the network scores
  std::vector<cv::Rect2d> crops;
  VerifyStats st;
  for (size_t i = 0; i < objects.size(); ++i) {
    if (std::find(known.begin(), known.end(), objects[i]) == known.end() || !(boxes[i].area() > 0)) {
      ++st.skipped;
      continue;
    }
    seen.push_back(i);
    crops.push_back(boxes[i]);
  }
  if (!crops.empty()) {
    // Every object the ranker knows competes in the softmax, as when it ranks a region.
    const auto ranked = ranker.rank(image, crops);
    for (size_t k = 0; k < seen.size(); ++k) {
      double p = 0;
      for (const ObjectScore& s : ranked[k])
        if (s.object == objects[seen[k]]) p = s.score;
      out[seen[k]] = static_cast<float>(out[seen[k]] + o.weight * std::log(std::max(p, o.floor)));
    }
  }
  st.crops = static_cast<int>(crops.size());
  st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return out;
}

std::vector<Match> verifyByRanking(const std::vector<Match>& matches, const Model& model, const Ranker& ranker,
                                   const cv::Mat& image, const VerifyOptions& o, VerifyStats* stats) {
  std::vector<std::string> objects;
  std::vector<cv::Rect2d> boxes;
  std::vector<float> scores;
  for (const Match& m : matches) {
    const bool named = m.object_id >= 0 && static_cast<size_t>(m.object_id) < model.objects.size();
    objects.push_back(named ? model.objects[static_cast<size_t>(m.object_id)].name : std::string());
    boxes.emplace_back(m.box);
    scores.push_back(m.score);
  }
  VerifyStats st;
  const std::vector<float> verified = verifiedScores(objects, boxes, scores, ranker, image, o, &st);
  std::vector<Match> out;
  out.reserve(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    if (o.threshold > 0 && verified[i] < o.threshold) {
      ++st.dropped;
      continue;
    }
    out.push_back(matches[i]);
    out.back().score = verified[i];
  }
  std::stable_sort(out.begin(), out.end(), [](const Match& a, const Match& b) { return a.score > b.score; });
  if (stats) *stats = st;
  return out;
}

}  // namespace dtt
