// Metric primitives: IoU, rotation error, the PR curve and what is read off it.
#include "dtt/eval.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dtt::eval {

double iou(const cv::Rect2d& a, const cv::Rect2d& b) {
  if (a.width <= 0 || a.height <= 0 || b.width <= 0 || b.height <= 0) return 0;
  const double iw = std::min(a.x + a.width, b.x + b.width) - std::max(a.x, b.x);
  const double ih = std::min(a.y + a.height, b.y + b.height) - std::max(a.y, b.y);
  if (iw <= 0 || ih <= 0) return 0;
  const double inter = iw * ih;
  return inter / (a.area() + b.area() - inter);
}

double rotationErrorDeg(const cv::Matx33d& R_gt, const cv::Matx33d& R_det) {
  const cv::Matx33d D = R_gt.t() * R_det;
  const double c = std::clamp((cv::trace(D) - 1.0) / 2.0, -1.0, 1.0);  // clamp: rounding can leave [-1, 1]
  return std::acos(c) * 180.0 / CV_PI;
}

std::vector<PrPoint> prCurve(std::vector<Scored> dets, int npos) {
  std::stable_sort(dets.begin(), dets.end(), [](const Scored& a, const Scored& b) { return a.score > b.score; });
  std::vector<PrPoint> pr;
  int tp = 0, fp = 0;
  for (size_t i = 0; i < dets.size(); ++i) {
    (dets[i].tp ? tp : fp)++;
    // Equal scores enter together: a threshold cannot separate them.
    if (i + 1 < dets.size() && dets[i + 1].score == dets[i].score) continue;
    PrPoint p;
    p.threshold = dets[i].score;
    p.tp = tp;
    p.fp = fp;
    p.precision = static_cast<double>(tp) / (tp + fp);
    p.recall = npos > 0 ? static_cast<double>(tp) / npos : 0.0;
    p.f1 = p.precision + p.recall > 0 ? 2 * p.precision * p.recall / (p.precision + p.recall) : 0.0;
    pr.push_back(p);
  }
  return pr;
}

double averagePrecision(const std::vector<PrPoint>& pr) {
  // Sum of recall steps times the best precision at that recall or beyond.
  double ap = 0, prev_r = 0, best_p = 0;
  std::vector<double> interp(pr.size());
  for (size_t i = pr.size(); i-- > 0;) {
    best_p = std::max(best_p, pr[i].precision);
    interp[i] = best_p;
  }
  for (size_t i = 0; i < pr.size(); ++i) {
    ap += (pr[i].recall - prev_r) * interp[i];
    prev_r = pr[i].recall;
  }
  return ap;
}

double areaUnderCurve(const std::vector<PrPoint>& pr) {
  if (pr.empty()) return 0;
  double area = pr[0].recall * pr[0].precision;  // from (0, p_first) to the first point
  for (size_t i = 1; i < pr.size(); ++i)
    area += (pr[i].recall - pr[i - 1].recall) * (pr[i].precision + pr[i - 1].precision) / 2.0;
  return area;
}

double precisionAtRecall(const std::vector<PrPoint>& pr, double r) {
  double best = 0;
  for (const auto& p : pr)
    if (p.recall >= r - 1e-12) best = std::max(best, p.precision);
  return best;
}

}  // namespace dtt::eval
