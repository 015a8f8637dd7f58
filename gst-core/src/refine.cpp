#include "dtt/refine.hpp"

#include "dtt/nms.hpp"

#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace dtt {

bool parseRefineMode(const std::string& s, RefineMode& mode) {
  if (s == "none") mode = RefineMode::None;
  else if (s == "fast") mode = RefineMode::Fast;
  else if (s == "full") mode = RefineMode::Full;
  else return false;
  return true;
}

const char* refineModeName(RefineMode mode) {
  switch (mode) {
    case RefineMode::Fast: return "fast";
    case RefineMode::Full: return "full";
    default: return "none";
  }
}

namespace {

struct Stage {
  double sigma;     // blur before the gradients
  float radius;     // search along the normal, pixels
  int iterations;
};

// Coarse to fine: a wide search on a smoother image first catches the grid's worst case (half a
// spreading cell and half a rotation step, several pixels at a long part's ends), then narrow
// searches on the sharper image pin the edges down.
std::vector<Stage> stagesFor(RefineMode mode) {
  if (mode == RefineMode::Fast) return {{3.0, 12.0f, 2}, {1.5, 4.0f, 2}, {1.0, 1.5f, 2}};
  return {{3.0, 12.0f, 4}, {1.5, 4.0f, 4}, {1.0, 1.5f, 6}};
}

constexpr float kFitRadius = 1.0f;      // px: an edge point is found when an edge lies this close (2 px let
                                        // partial matches on neighbouring parts pass: pile precision 0.97 -> 0.68)

}  // namespace

bool refineMatch(const cv::Mat& gray, const Model& model, Match& m, RefineMode mode) {
  if (mode == RefineMode::None || gray.empty() || gray.type() != CV_8U) return false;
  Similarity2D s;
  if (!templatePlacement(model, m, s)) return false;
  if (m.placed) s = m.placement;  // start from a placement given (a second pass)
  const ObjectShape& shape = model.shapes[model.templates[m.template_id].shape_id];
  if (shape.edges.size() < 8) return false;

  // Edge points: all, or for Fast an even subset.
  std::vector<const EdgePoint*> pts;
  const size_t cap = mode == RefineMode::Fast ? 128 : shape.edges.size();
  const double step = std::max(1.0, static_cast<double>(shape.edges.size()) / cap);
  for (double i = 0; i < shape.edges.size() && pts.size() < cap; i += step) pts.push_back(&shape.edges[static_cast<size_t>(i)]);

  const std::vector<Stage> stages = stagesFor(mode);
  const Similarity2D start = s;
  const double extent = std::max(shape.rbox.size.width, shape.rbox.size.height) * s.scale;
  // The frame around the part, with room for the widest search.
  const cv::Rect2f placed = cv::RotatedRect(placeBox(shape, s)).boundingRect2f();
  const int margin = 16;
  const cv::Rect roi = cv::Rect(static_cast<int>(std::floor(placed.x)) - margin, static_cast<int>(std::floor(placed.y)) - margin,
                                static_cast<int>(std::ceil(placed.width)) + 2 * margin,
                                static_cast<int>(std::ceil(placed.height)) + 2 * margin) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
  if (roi.width < 8 || roi.height < 8) return false;
  const cv::Mat patch = gray(roi);
  const cv::Point2f off(static_cast<float>(roi.x), static_cast<float>(roi.y));

  double sigma_done = -1;
  cv::Mat gx, gy;
  int found = 0;
  for (const Stage& st : stages) {
    // The blur in the shape's units, where its edges were found at ShapeParams' sigma (1 px):
    // a part shown at scale s needs s times the blur in the frame for its edges to sit alike.
    const double sigma = st.sigma * s.scale;
    if (std::fabs(sigma - sigma_done) > 0.05) {
      edgeGradients(patch, sigma, gx, gy);
      sigma_done = sigma;
    }
    for (int it = 0; it < st.iterations; ++it) {
      Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
      Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
      std::vector<double> res;
      std::vector<Eigen::Vector4d> rows;
      std::vector<double> targets;
      res.reserve(pts.size());
      for (const EdgePoint* e : pts) {
        const cv::Point2d q = s.apply(cv::Point2d(e->x, e->y));
        const cv::Vec2d n = s.turn(cv::Vec2d(e->nx, e->ny));
        const float t = findEdgeAlong(gx, gy, cv::Point2f(static_cast<float>(q.x) - off.x, static_cast<float>(q.y) - off.y),
                                      cv::Vec2f(static_cast<float>(n[0]), static_cast<float>(n[1])), st.radius, kEdgeMinMagnitude,
                                      true);
        if (!std::isfinite(t)) continue;
        // Row of n . (t0 + M p) = n . (q + t n), in (x, y, a, b) with M = [a b; -b a].
        rows.emplace_back(n[0], n[1], n[0] * e->x + n[1] * e->y, n[0] * e->y - n[1] * e->x);
        targets.push_back(n[0] * q.x + n[1] * q.y + t);
        res.push_back(t);
      }
      found = static_cast<int>(rows.size());
      if (found < std::max<int>(8, static_cast<int>(pts.size() / 5))) return false;
      const double c = tukeyCutoff(res, 0.5, st.radius);  // never under half a pixel
      for (size_t i = 0; i < rows.size(); ++i) {
        const double w = tukeyWeight(res[i], c);
        if (w <= 0) continue;
        A += w * rows[i] * rows[i].transpose();
        rhs += w * targets[i] * rows[i];
      }
      Eigen::LDLT<Eigen::Matrix4d> ldlt(A);
      if (ldlt.info() != Eigen::Success) return false;
      const Eigen::Vector4d x = ldlt.solve(rhs);
      if (!x.allFinite()) return false;
      Similarity2D next;
      next.x = x[0];
      next.y = x[1];
      next.angle = std::atan2(x[3], x[2]) * 180.0 / CV_PI;
      next.scale = std::hypot(x[2], x[3]);
      // Converged when no point of the part moves by more than a thousandth of a pixel.
      const double moved = std::hypot(next.x - s.x, next.y - s.y) +
                           extent * (std::fabs(next.scale - s.scale) / std::max(1e-9, s.scale) +
                                     std::fabs(std::remainder(next.angle - s.angle, 360.0)) * CV_PI / 180.0);
      s = next;
      if (!(s.scale > 0) || std::fabs(std::log(s.scale / start.scale)) > std::log(1.2) ||
          std::fabs(std::remainder(s.angle - start.angle, 360.0)) > 15.0 ||
          std::hypot(s.x - start.x, s.y - start.y) > 0.5 * extent)
        return false;
      if (moved < 1e-3) break;
    }
  }
  // Fit: the share of the shape's silhouette points (all points when it has none) with an edge
  // within a pixel at the final placement. The outline is what every instance shows; texture
  // and highlights inside differ from part to part.
  int near = 0, counted = 0;
  const bool any_silhouette = std::any_of(pts.begin(), pts.end(), [](const EdgePoint* e) { return e->silhouette; });
  for (const EdgePoint* e : pts) {
    if (any_silhouette && !e->silhouette) continue;
    ++counted;
    const cv::Point2d q = s.apply(cv::Point2d(e->x, e->y));
    const cv::Vec2d n = s.turn(cv::Vec2d(e->nx, e->ny));
    const float t = findEdgeAlong(gx, gy, cv::Point2f(static_cast<float>(q.x) - off.x, static_cast<float>(q.y) - off.y),
                                  cv::Vec2f(static_cast<float>(n[0]), static_cast<float>(n[1])), kFitRadius, kEdgeMinMagnitude, true);
    near += std::isfinite(t);
  }
  s.angle = std::remainder(s.angle, 360.0);
  m.placement = s;
  m.placed = true;
  m.refined = true;
  m.fit = counted ? static_cast<float>(near) / static_cast<float>(counted) : 0.0f;
  m.rbox = placeBox(shape, s);
  const std::vector<cv::Point2f> outline = placeOutline(shape, s);
  m.box = cv::boundingRect(outline);
  return true;
}

std::vector<Match> refineMatches(const cv::Mat& frame, const Model& model, const std::vector<Match>& matches,
                                 const RefineOptions& options) {
  if (options.mode == RefineMode::None) return matches;
  cv::Mat gray;
  if (frame.channels() == 3) cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
  else if (frame.channels() == 4) cv::cvtColor(frame, gray, cv::COLOR_BGRA2GRAY);
  else gray = frame;
  NmsOptions dup;
  dup.iou = options.duplicate_iou;
  dup.mode = NmsMode::PerObject;
  dup.overlap = NmsOverlap::RotatedBox;
  std::vector<Match> out = nms(matches, dup);
  if (gray.type() != CV_8U) return out;
  std::vector<Match> kept;
  kept.reserve(out.size());
  for (Match& m : out) {
    Similarity2D unused;
    const bool has_shape = templatePlacement(model, m, unused);  // its template has a shape
    const bool ok = refineMatch(gray, model, m, options.mode);
    if (options.min_fit > 0 && has_shape && (!ok || m.fit < options.min_fit)) continue;
    kept.push_back(m);
  }
  return kept;
}

}  // namespace dtt
