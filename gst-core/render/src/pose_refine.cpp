#include "dtt/pose_refine.hpp"

#include "dtt/nms.hpp"
#include "dtt/shape.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <set>

namespace dtt {
namespace {

struct ContourPoint {
  cv::Vec3d X;  // object coordinates
  cv::Vec2d n;  // image normal at the rendering, unit
};

struct Stage {
  double sigma;
  float radius;
};


double angleDeg(const cv::Matx33d& A, const cv::Matx33d& B) {
  const cv::Matx33d D = A.t() * B;
  const double c = std::clamp((cv::trace(D) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / CV_PI;
}

// The silhouette of `mesh` at `pose`, rendered in the part of the frame around it: up to
// `count` points along its outer contour, lifted to 3D through the depth buffer.
std::vector<ContourPoint> silhouette(const Mesh& mesh, const Camera& camera, const Pose& pose, Renderer& renderer,
                                     int count, cv::Rect& roi) {
  std::vector<ContourPoint> out;
  const double z = pose.t[2], radius = mesh.radius();
  if (!(z > radius * 1.05)) return out;
  const double u0 = camera.fx * pose.t[0] / z + camera.cx, v0 = camera.fy * pose.t[1] / z + camera.cy;
  const double r = std::max(camera.fx, camera.fy) * radius / std::sqrt(z * z - radius * radius) + 16;
  roi = cv::Rect(static_cast<int>(std::floor(u0 - r)), static_cast<int>(std::floor(v0 - r)),
                 static_cast<int>(std::ceil(2 * r)), static_cast<int>(std::ceil(2 * r))) &
        cv::Rect(0, 0, camera.width, camera.height);
  if (roi.width < 16 || roi.height < 16) return out;
  Camera crop = camera;
  crop.cx -= roi.x;
  crop.cy -= roi.y;
  crop.width = roi.width;
  crop.height = roi.height;
  const RenderedView view = renderer.render(mesh, pose, crop);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(view.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  size_t total = 0;
  for (const auto& c : contours) total += c.size();
  if (total < 20) return out;
  cv::Mat soft;
  view.mask.convertTo(soft, CV_32F, 1.0 / 255);
  cv::GaussianBlur(soft, soft, cv::Size(), 1.5);
  cv::Mat gx, gy;
  cv::Sobel(soft, gx, CV_32F, 1, 0, 3);
  cv::Sobel(soft, gy, CV_32F, 0, 1, 3);
  const double step = std::max(1.0, static_cast<double>(total) / count);
  const cv::Matx33d Rt = pose.R.t();
  double next = 0;
  size_t index = 0;
  for (const auto& c : contours)
    for (const cv::Point& p : c) {
      if (index++ < next) continue;
      next += step;
      const float d = view.depth.at<float>(p);
      const float ax = gx.at<float>(p), ay = gy.at<float>(p), m = std::hypot(ax, ay);
      if (!(d > 0) || m <= 1e-6f) continue;
      // The edge lies half a pixel outside the last pixel the silhouette covers (the normal, the
      // soft mask's gradient, points inwards).
      const cv::Vec2d n(ax / m, ay / m);
      const double ex = p.x - 0.5 * n[0], ey = p.y - 0.5 * n[1];
      const cv::Vec3d Xc(d * (ex - crop.cx) / crop.fx, d * (ey - crop.cy) / crop.fy, d);
      out.push_back({Rt * (Xc - pose.t), n});
    }
  // Inner edges: where the rendered shading or colour changes (creases, texture), local maxima
  // of the rendered image's gradient inside the silhouette, one per 3 x 3 px cell, as many again
  // (Sobel magnitude 25: softer shading edges carry the out-of-plane turn; at 40 or 80 the
  // rendered-view test ended 1.5-2 deg off instead of within 1-1.5).
  cv::Mat shade, sx, sy;
  cv::cvtColor(view.colour, shade, cv::COLOR_BGR2GRAY);
  edgeGradients(shade, 1.0, sx, sy);
  cv::Mat inner;
  cv::erode(view.mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
  struct Cand { cv::Point p; float mag; cv::Vec2d n; };
  std::vector<Cand> cands;
  for (int y = 1; y + 1 < inner.rows; y += 1)
    for (int x = 1; x + 1 < inner.cols; x += 1) {
      if (!inner.at<uint8_t>(y, x)) continue;
      const float ax = sx.at<float>(y, x), ay = sy.at<float>(y, x), m = std::hypot(ax, ay);
      if (m < 25.0f) continue;
      const cv::Vec2f n(ax / m, ay / m);
      const float t = findEdgeAlong(sx, sy, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), n, 0.75f, 25.0f, true);
      if (!(std::fabs(t) <= 0.5f)) continue;
      cands.push_back({cv::Point(x, y), m, cv::Vec2d(n[0], n[1])});
    }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.mag > b.mag; });
  std::set<std::pair<int, int>> used;
  const size_t silhouette_points = out.size();
  for (const Cand& c : cands) {
    if (out.size() >= silhouette_points + static_cast<size_t>(count)) break;
    if (!used.insert({c.p.x / 3, c.p.y / 3}).second) continue;
    const float d = view.depth.at<float>(c.p);
    if (!(d > 0)) continue;
    const cv::Vec3d Xc(d * (c.p.x - crop.cx) / crop.fx, d * (c.p.y - crop.cy) / crop.fy, d);
    out.push_back({Rt * (Xc - pose.t), c.n});
  }
  return out;
}

}  // namespace

PoseRefineResult refinePose(const cv::Mat& gray, const Mesh& mesh, const Camera& camera, const Pose& start,
                            Renderer& renderer, const PoseRefineOptions& o) {
  PoseRefineResult res;
  res.pose = start;
  if (gray.empty() || gray.type() != CV_8U || !start.valid || !camera.valid || mesh.indices.empty()) return res;
  Camera cam = camera;
  if (cam.width <= 0 || cam.height <= 0) {
    cam.width = gray.cols;
    cam.height = gray.rows;
  }
  if (cam.width != gray.cols || cam.height != gray.rows) return res;
  // Coarse to fine: wide searches on a smooth image first, then narrow ones on a sharp one.
  std::vector<Stage> stages;
  for (int i = 0; i < std::max(1, o.renders); ++i) {
    const double f = o.renders > 1 ? static_cast<double>(i) / (o.renders - 1) : 1.0;
    stages.push_back({2.5 - 1.5 * f, static_cast<float>(12.0 - 10.0 * f)});
  }
  Pose pose = start;
  const double radius = mesh.radius();
  std::vector<ContourPoint> pts;
  cv::Rect roi;
  cv::Mat gx, gy;
  for (const Stage& st : stages) {
    pts = silhouette(mesh, cam, pose, renderer, o.points, roi);
    ++res.renders;
    if (pts.size() < 20) return res;
    // Gradients of the frame around the part, with room for the search.
    const cv::Rect area = (roi - cv::Point(16, 16) + cv::Size(32, 32)) & cv::Rect(0, 0, gray.cols, gray.rows);
    edgeGradients(gray(area), st.sigma, gx, gy);
    for (int step = 0; step < o.steps; ++step) {
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      std::vector<Eigen::Matrix<double, 6, 1>> rows;
      std::vector<double> res_t;
      for (const ContourPoint& p : pts) {
        const cv::Vec3d Xc = pose.R * p.X + pose.t;
        if (!(Xc[2] > 1e-6)) continue;
        const double u = cam.fx * Xc[0] / Xc[2] + cam.cx, v = cam.fy * Xc[1] / Xc[2] + cam.cy;
        const float t = findEdgeAlong(gx, gy, cv::Point2f(static_cast<float>(u - area.x), static_cast<float>(v - area.y)),
                                      cv::Vec2f(static_cast<float>(p.n[0]), static_cast<float>(p.n[1])), st.radius,
                                      kEdgeMinMagnitude, true);
        if (!std::isfinite(t)) continue;
        // d(u, v)/d(Xc), then d(Xc)/d(omega, v) = [-[Xc]x | I].
        const double iz = 1.0 / Xc[2];
        Eigen::Matrix<double, 2, 3> P;
        P << cam.fx * iz, 0, -cam.fx * Xc[0] * iz * iz, 0, cam.fy * iz, -cam.fy * Xc[1] * iz * iz;
        Eigen::Matrix<double, 3, 6> D;
        D << 0, Xc[2], -Xc[1], 1, 0, 0,
             -Xc[2], 0, Xc[0], 0, 1, 0,
             Xc[1], -Xc[0], 0, 0, 0, 1;
        const Eigen::Matrix<double, 1, 2> n(p.n[0], p.n[1]);
        rows.push_back((n * P * D).transpose());
        res_t.push_back(t);
      }
      if (rows.size() < std::max<size_t>(12, pts.size() / 5)) return res;
      const double c = tukeyCutoff(res_t, 0.75, st.radius);
      for (size_t i = 0; i < rows.size(); ++i) {
        const double w = tukeyWeight(res_t[i], c);
        if (w <= 0) continue;
        A += w * rows[i] * rows[i].transpose();
        b += w * res_t[i] * rows[i];
      }
      A.diagonal() *= 1.0 + 1e-3;  // a little damping: depth is weakly seen by a silhouette
      const Eigen::Matrix<double, 6, 1> d = A.ldlt().solve(b);
      if (!d.allFinite()) return res;
      cv::Matx33d dR;
      cv::Rodrigues(cv::Vec3d(d[0], d[1], d[2]), dR);
      pose.R = dR * pose.R;
      pose.t = dR * pose.t + cv::Vec3d(d[3], d[4], d[5]);
      if (angleDeg(pose.R, start.R) > 45 || cv::norm(pose.t - start.t) > 2 * radius || !(pose.t[2] > radius))
        return res;
      if (cv::norm(cv::Vec3d(d[0], d[1], d[2])) * radius + cv::norm(cv::Vec3d(d[3], d[4], d[5])) < 1e-3) break;
    }
  }
  // Fit at the final pose, on the last rendering's points.
  int near = 0;
  const cv::Rect area = (roi - cv::Point(16, 16) + cv::Size(32, 32)) & cv::Rect(0, 0, gray.cols, gray.rows);
  for (const ContourPoint& p : pts) {
    const cv::Vec3d Xc = pose.R * p.X + pose.t;
    const double u = cam.fx * Xc[0] / Xc[2] + cam.cx, v = cam.fy * Xc[1] / Xc[2] + cam.cy;
    near += std::isfinite(findEdgeAlong(gx, gy, cv::Point2f(static_cast<float>(u - area.x), static_cast<float>(v - area.y)),
                                        cv::Vec2f(static_cast<float>(p.n[0]), static_cast<float>(p.n[1])), 1.0f,
                                        kEdgeMinMagnitude, true));
  }
  res.fit = pts.empty() ? 0.0f : static_cast<float>(near) / static_cast<float>(pts.size());
  res.pose = pose;
  res.ok = true;
  return res;
}

std::vector<Pose> poseStarts(const Model& model, const Match& m, const std::vector<Match>& raw, int count,
                             const Camera* camera, double separation_deg) {
  std::vector<Pose> starts;
  const Pose own = estimatePose(model, m, camera);
  if (!own.valid) return starts;
  starts.push_back(own);
  for (const Match& c : raw) {  // raw matches come best first
    if (static_cast<int>(starts.size()) >= count) break;
    if (c.object_id != m.object_id || c.template_id == m.template_id || iou(c.box, m.box) < 0.5) continue;
    const Pose p = estimatePose(model, c, camera);
    if (!p.valid) continue;
    bool distinct = true;
    for (const Pose& q : starts) distinct = distinct && angleDeg(q.R, p.R) >= separation_deg;
    if (distinct) starts.push_back(p);
  }
  return starts;
}

PoseRefineResult refinePoseFromStarts(const cv::Mat& gray, const Mesh& mesh, const Camera& camera,
                                      const std::vector<Pose>& starts, Renderer& renderer, const PoseRefineOptions& o) {
  PoseRefineResult best;
  if (starts.empty()) return best;
  best.pose = starts.front();
  PoseRefineOptions brief = o;
  brief.renders = 2;
  brief.steps = 3;
  for (const Pose& s : starts) {
    const PoseRefineResult r = refinePose(gray, mesh, camera, s, renderer, brief);
    best.renders += r.renders;
    if (r.ok && (!best.ok || r.fit > best.fit)) {
      const int renders = best.renders;
      best = r;
      best.renders = renders;
    }
  }
  if (!best.ok) return best;
  const int renders = best.renders;
  PoseRefineResult full = refinePose(gray, mesh, camera, best.pose, renderer, o);
  full.renders += renders;
  if (!full.ok) {
    best.renders = full.renders;
    return best;
  }
  return full;
}

}  // namespace dtt
