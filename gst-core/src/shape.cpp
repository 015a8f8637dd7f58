#include "dtt/shape.hpp"

#include "dtt/model.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace dtt {

cv::Point2d Similarity2D::apply(cv::Point2d p) const {
  const double r = angle * CV_PI / 180.0, a = scale * std::cos(r), b = scale * std::sin(r);
  return {x + a * p.x + b * p.y, y - b * p.x + a * p.y};
}

cv::Vec2d Similarity2D::turn(cv::Vec2d v) const {
  const double r = angle * CV_PI / 180.0, c = std::cos(r), s = std::sin(r);
  return {c * v[0] + s * v[1], -s * v[0] + c * v[1]};
}

void edgeGradients(const cv::Mat& gray, double sigma, cv::Mat& gx, cv::Mat& gy) {
  CV_Assert(gray.type() == CV_8U);
  cv::Mat g;
  if (sigma > 0) cv::GaussianBlur(gray, g, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  else g = gray;
  cv::Sobel(g, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
  cv::Sobel(g, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
}

namespace {

float bilinear(const cv::Mat& m, float x, float y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return 0.0f;
  const float fx = x - x0, fy = y - y0;
  const float* r0 = m.ptr<float>(y0) + x0;
  const float* r1 = m.ptr<float>(y0 + 1) + x0;
  return (r0[0] * (1 - fx) + r0[1] * fx) * (1 - fy) + (r1[0] * (1 - fx) + r1[1] * fx) * fy;
}

}  // namespace

double tukeyWeight(double r, double c) {
  if (std::fabs(r) >= c) return 0;
  const double u = r / c;
  return (1 - u * u) * (1 - u * u);
}

double tukeyCutoff(const std::vector<double>& residuals, double lo, double hi) {
  if (residuals.empty()) return lo;
  std::vector<double> a(residuals.size());
  for (size_t i = 0; i < a.size(); ++i) a[i] = std::fabs(residuals[i]);
  std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
  return std::clamp(4.685 * 1.4826 * a[a.size() / 2], lo, hi);
}

float findEdgeAlong(const cv::Mat& gx, const cv::Mat& gy, cv::Point2f p, cv::Vec2f n, float radius,
                    float min_magnitude, bool prefer_near) {
  constexpr float kStep = 0.5f;  // half-pixel samples: the parabola then sees the peak's shape
  const int K = std::max(1, static_cast<int>(std::ceil(radius / kStep))) + 1;
  float proj[128];
  const int count = std::min(2 * K + 1, 128);
  const int k0 = count / 2;
  for (int i = 0; i < count; ++i) {
    const float t = (i - k0) * kStep;
    const float x = p.x + t * n[0], y = p.y + t * n[1];
    proj[i] = std::fabs(bilinear(gx, x, y) * n[0] + bilinear(gy, x, y) * n[1]);
  }
  float best = std::numeric_limits<float>::quiet_NaN(), best_key = std::numeric_limits<float>::max();
  for (int i = 1; i + 1 < count; ++i) {
    const float v = proj[i];
    if (v < min_magnitude || v < proj[i - 1] || v <= proj[i + 1]) continue;
    const float t = (i - k0) * kStep;
    if (std::fabs(t) > radius) continue;
    // The gradient there must point along n (either sign): |cos| >= 0.8.
    const float x = p.x + t * n[0], y = p.y + t * n[1];
    const float ax = bilinear(gx, x, y), ay = bilinear(gy, x, y);
    const float mag = std::hypot(ax, ay);
    if (mag <= 0 || std::fabs(ax * n[0] + ay * n[1]) < 0.8f * mag) continue;
    const float key = prefer_near ? std::fabs(t) : -v;
    if (key >= best_key) continue;
    // A blurred step's gradient is a Gaussian across the edge, whose logarithm is a parabola:
    // interpolating the logarithms puts the peak without the plain parabola's pull to samples.
    const float l = std::log(std::max(proj[i - 1], 1e-3f)), c = std::log(v), r = std::log(std::max(proj[i + 1], 1e-3f));
    const float den = l - 2 * c + r;
    const float d = den < 0 ? 0.5f * (l - r) / den : 0.0f;
    best_key = key;
    best = t + std::clamp(d, -0.5f, 0.5f) * kStep;
  }
  return best;
}

ObjectShape makeObjectShape(const cv::Mat& image, const cv::Mat& mask_in, cv::Point2f origin,
                            const ShapeParams& sp) {
  if (image.empty() || mask_in.empty() || image.size() != mask_in.size())
    throw std::invalid_argument("shape: image and mask must be non-empty and the same size");
  cv::Mat gray;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  else gray = image;
  if (gray.type() != CV_8U) throw std::invalid_argument("shape: the image must be 8-bit");
  const cv::Mat mask = mask_in > 0;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  size_t best = contours.size();
  double best_area = 0;
  for (size_t i = 0; i < contours.size(); ++i)
    if (const double a = cv::contourArea(contours[i]); a > best_area) { best_area = a; best = i; }
  if (best == contours.size()) throw std::invalid_argument("shape: the mask is empty");

  ObjectShape s;
  s.origin = origin;
  std::vector<cv::Point> simple;
  cv::approxPolyDP(contours[best], simple, 0.5, true);
  for (const cv::Point& q : simple) s.outline.emplace_back(q.x - origin.x, q.y - origin.y);
  s.rbox = cv::minAreaRect(s.outline);

  // Edge points: local maxima of the gradient along its own direction, inside the mask grown by
  // 2 px (the silhouette's edge lies on the border), one per spacing cell (the strongest).
  cv::Mat gx, gy;
  edgeGradients(gray, sp.blur_sigma, gx, gy);
  cv::Mat band;
  cv::dilate(mask, band, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  const float cell = std::max(1.0f, sp.spacing);
  struct Cand { EdgePoint p; float mag; };
  std::vector<Cand> cands;
  for (int y = 1; y + 1 < gray.rows; ++y)
    for (int x = 1; x + 1 < gray.cols; ++x) {
      if (!band.at<uint8_t>(y, x)) continue;
      const float ax = gx.at<float>(y, x), ay = gy.at<float>(y, x), mag = std::hypot(ax, ay);
      if (mag < sp.min_magnitude) continue;
      const cv::Vec2f n(ax / mag, ay / mag);
      const float t = findEdgeAlong(gx, gy, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), n, 0.75f,
                                    sp.min_magnitude, true);
      if (!(std::fabs(t) <= 0.5f)) continue;  // the maximum belongs to a neighbouring pixel
      cands.push_back({{x + t * n[0] - origin.x, y + t * n[1] - origin.y, n[0], n[1]}, mag});
    }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.mag > b.mag; });
  auto key = [&](const EdgePoint& p) {
    return std::make_pair(static_cast<long>(std::floor(p.x / cell)), static_cast<long>(std::floor(p.y / cell)));
  };
  std::set<std::pair<long, long>> used;
  for (Cand& c : cands)
    if (used.insert(key(c.p)).second) {
      c.p.silhouette = std::fabs(cv::pointPolygonTest(s.outline, cv::Point2f(c.p.x, c.p.y), true)) <= 2.0;
      s.edges.push_back(c.p);
    }
  if (static_cast<int>(s.edges.size()) > sp.max_points) {  // thin evenly, keeping the order of strength
    std::vector<EdgePoint> thin;
    const double step = static_cast<double>(s.edges.size()) / sp.max_points;
    for (int i = 0; i < sp.max_points; ++i) thin.push_back(s.edges[static_cast<size_t>(i * step)]);
    s.edges.swap(thin);
  }
  return s;
}

bool templatePlacement(const Model& model, const Match& m, Similarity2D& out) {
  if (m.template_id < 0 || m.template_id >= static_cast<int>(model.templates.size())) return false;
  const Template& t = model.templates[m.template_id];
  if (t.shape_id < 0 || t.shape_id >= static_cast<int>(model.shapes.size())) return false;
  out.x = m.x + t.anchor.x;
  out.y = m.y + t.anchor.y;
  out.angle = t.rotation;
  out.scale = t.scale;
  return true;
}

cv::RotatedRect placeBox(const ObjectShape& shape, const Similarity2D& s) {
  const cv::Point2d c = s.apply(cv::Point2d(shape.rbox.center));
  return cv::RotatedRect(cv::Point2f(static_cast<float>(c.x), static_cast<float>(c.y)),
                         cv::Size2f(static_cast<float>(shape.rbox.size.width * s.scale),
                                    static_cast<float>(shape.rbox.size.height * s.scale)),
                         static_cast<float>(shape.rbox.angle - s.angle));
}

std::vector<cv::Point2f> placeOutline(const ObjectShape& shape, const Similarity2D& s) {
  std::vector<cv::Point2f> out;
  out.reserve(shape.outline.size());
  for (const cv::Point2f& p : shape.outline) {
    const cv::Point2d q = s.apply(cv::Point2d(p));
    out.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
  }
  return out;
}

void placeMatch(const Model& model, Match& m) {
  m.placed = templatePlacement(model, m, m.placement);
  if (m.placed) {
    m.rbox = placeBox(model.shapes[model.templates[m.template_id].shape_id], m.placement);
  } else {
    m.rbox = cv::RotatedRect(cv::Point2f(m.box.x + m.box.width * 0.5f, m.box.y + m.box.height * 0.5f),
                             cv::Size2f(static_cast<float>(m.box.width), static_cast<float>(m.box.height)), 0.0f);
  }
}

std::vector<cv::Point2f> matchContour(const Model& model, const Match& m) {
  if (m.template_id < 0 || m.template_id >= static_cast<int>(model.templates.size())) return {};
  const Template& t = model.templates[m.template_id];
  if (m.placed && t.shape_id >= 0 && t.shape_id < static_cast<int>(model.shapes.size()))
    return placeOutline(model.shapes[t.shape_id], m.placement);
  std::vector<cv::Point2f> pts;
  if (!t.levels.empty())
    for (const Feature& f : t.levels[0].features) pts.emplace_back(static_cast<float>(m.x + f.x), static_cast<float>(m.y + f.y));
  return pts;
}

std::string validateShapes(const Model& model) {
  std::ostringstream e;
  for (size_t i = 0; i < model.shapes.size(); ++i) {
    const ObjectShape& s = model.shapes[i];
    if (s.object_id < 0 || s.object_id >= static_cast<int>(model.objects.size())) {
      e << "shape " << i << " names object " << s.object_id << ", which does not exist";
      return e.str();
    }
    if (s.outline.size() < 3) {
      e << "shape " << i << " has an outline of " << s.outline.size() << " points";
      return e.str();
    }
    auto finite = [](float v) { return std::isfinite(v) && std::fabs(v) < 1e6f; };
    for (const cv::Point2f& p : s.outline)
      if (!finite(p.x) || !finite(p.y)) { e << "shape " << i << " has a non-finite outline point"; return e.str(); }
    for (const EdgePoint& p : s.edges)
      if (!finite(p.x) || !finite(p.y) || !(std::fabs(std::hypot(p.nx, p.ny) - 1.0f) < 1e-3f)) {
        e << "shape " << i << " has a bad edge point (non-finite, or a normal that is not a unit vector)";
        return e.str();
      }
    if (!finite(s.origin.x) || !finite(s.origin.y) || !finite(s.rbox.center.x) || !finite(s.rbox.center.y) || !(s.rbox.size.width >= 0) ||
        !(s.rbox.size.height >= 0) || !finite(s.rbox.angle)) {
      e << "shape " << i << " has a bad rotated box";
      return e.str();
    }
  }
  for (const Template& t : model.templates) {
    if (t.shape_id < -1 || t.shape_id >= static_cast<int>(model.shapes.size())) {
      e << "template " << t.id << " names shape " << t.shape_id << ", which does not exist";
      return e.str();
    }
    if (t.shape_id >= 0 && model.shapes[t.shape_id].object_id != t.object_id) {
      e << "template " << t.id << " is of object " << t.object_id << " but its shape " << t.shape_id
        << " of object " << model.shapes[t.shape_id].object_id;
      return e.str();
    }
  }
  return {};
}

}  // namespace dtt
