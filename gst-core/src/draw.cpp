#include "dtt/draw.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace dtt {

bool parseDrawFlags(const std::string& s, unsigned& flags) {
  unsigned f = 0;
  std::string part;
  std::string text = s;
  std::replace(text.begin(), text.end(), ',', '+');
  std::stringstream in(text);
  while (std::getline(in, part, '+')) {
    if (part == "box") f |= kDrawBox;
    else if (part == "rbox") f |= kDrawRotatedBox;
    else if (part == "contour") f |= kDrawContour;
    else if (part == "label") f |= kDrawLabel;
    else if (part == "features") f |= kDrawFeatures;
    else if (part == "pose") f |= kDrawPose;
    else return false;
  }
  flags = f;
  return true;
}

cv::Scalar objectColour(int object_id) {
  static const cv::Scalar palette[] = {{0, 255, 0}, {0, 128, 255}, {255, 0, 255}, {255, 255, 0},
                                       {0, 0, 255}, {255, 0, 0},   {0, 255, 255}, {128, 255, 128}};
  return palette[(object_id < 0 ? 0 : object_id) % 8];
}

namespace {

cv::Scalar orientationColour(int label) {
  static const cv::Scalar c[8] = {{0, 0, 255}, {0, 128, 255}, {0, 255, 255}, {0, 255, 0},
                                  {255, 255, 0}, {255, 0, 0}, {255, 0, 255}, {128, 0, 255}};
  return c[label & 7];
}

DrawPrimitive polyline(const cv::Scalar& c, std::vector<cv::Point2f> pts, bool closed, int thickness) {
  DrawPrimitive p;
  p.kind = DrawPrimitive::Polyline;
  p.colour = c;
  p.points = std::move(pts);
  p.closed = closed;
  p.size = static_cast<float>(thickness);
  return p;
}

}  // namespace

std::vector<DrawPrimitive> detectionPrimitives(const Model* model, const Match& m, const std::string& label,
                                               const Pose* pose, const Camera* camera, unsigned flags, int thickness) {
  std::vector<DrawPrimitive> out;
  const cv::Scalar colour = objectColour(m.object_id);
  const bool have_template = model && m.template_id >= 0 && m.template_id < static_cast<int>(model->templates.size());
  if (flags & kDrawBox) {
    const cv::Rect& b = m.box;
    out.push_back(polyline(colour, {cv::Point2f(b.x, b.y), cv::Point2f(b.x + b.width, b.y),
                                    cv::Point2f(b.x + b.width, b.y + b.height), cv::Point2f(b.x, b.y + b.height)},
                           true, thickness));
  }
  if ((flags & kDrawRotatedBox) && m.rbox.size.area() > 0) {
    std::vector<cv::Point2f> q(4);
    m.rbox.points(q.data());
    out.push_back(polyline(colour, q, true, std::max(1, thickness - 1)));
  }
  if ((flags & kDrawContour) && have_template) {
    const std::vector<cv::Point2f> c = matchContour(*model, m);
    if (m.placed && model->templates[m.template_id].shape_id >= 0) {
      out.push_back(polyline(colour, c, true, thickness));
    } else {
      for (const cv::Point2f& p : c) {  // no outline: the feature points, as dots
        DrawPrimitive d;
        d.kind = DrawPrimitive::Dot;
        d.colour = colour;
        d.points = {p};
        d.size = 1.5f;
        out.push_back(d);
      }
    }
  }
  if ((flags & kDrawFeatures) && have_template && !model->templates[m.template_id].levels.empty()) {
    for (const Feature& f : model->templates[m.template_id].levels[0].features) {
      DrawPrimitive d;
      d.kind = DrawPrimitive::Dot;
      d.colour = orientationColour(f.label);
      d.points = {cv::Point2f(static_cast<float>(m.x + f.x), static_cast<float>(m.y + f.y))};
      d.size = 2;
      out.push_back(d);
    }
  }
  if ((flags & kDrawPose) && pose && pose->valid && camera && camera->valid && pose->t[2] > 0) {
    // Axes as long as half the box, at the object's depth.
    const double len = 0.5 * std::max(m.box.width, m.box.height) * pose->t[2] / camera->fx;
    auto project = [&](const cv::Vec3d& p) {
      return cv::Point2f(static_cast<float>(camera->fx * p[0] / p[2] + camera->cx),
                         static_cast<float>(camera->fy * p[1] / p[2] + camera->cy));
    };
    const cv::Vec3d o = pose->t;
    const cv::Scalar axis_colour[3] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
    for (int a = 0; a < 3; ++a) {
      const cv::Vec3d e = o + len * cv::Vec3d(pose->R(0, a), pose->R(1, a), pose->R(2, a));
      if (e[2] <= 0) continue;
      out.push_back(polyline(axis_colour[a], {project(o), project(e)}, false, thickness));
    }
  }
  if (flags & kDrawLabel) {
    DrawPrimitive t;
    t.kind = DrawPrimitive::Text;
    t.colour = colour;
    char text[160];
    std::snprintf(text, sizeof text, "%s %.1f%%", label.c_str(), m.score);
    t.text = text;
    t.points = {cv::Point2f(static_cast<float>(m.box.x), static_cast<float>(std::max(12, m.box.y - 4)))};
    t.size = 1;
    out.push_back(t);
  }
  return out;
}

void renderPrimitive(cv::Mat& image, const DrawPrimitive& p, double s, const cv::Scalar* colour) {
  const cv::Scalar c = colour ? *colour : p.colour;
  auto at = [&](const cv::Point2f& q) { return cv::Point(cvRound(q.x * s), cvRound(q.y * s)); };
  switch (p.kind) {
    case DrawPrimitive::Polyline: {
      std::vector<cv::Point> pts;
      for (const cv::Point2f& q : p.points) pts.push_back(at(q));
      if (pts.size() >= 2)
        cv::polylines(image, std::vector<std::vector<cv::Point>>{pts}, p.closed, c, std::max(1, cvRound(p.size * s)),
                      cv::LINE_AA);
      break;
    }
    case DrawPrimitive::Dot:
      for (const cv::Point2f& q : p.points) cv::circle(image, at(q), std::max(1, cvRound(p.size * s)), c, cv::FILLED);
      break;
    case DrawPrimitive::Text:
      if (!p.points.empty())
        cv::putText(image, p.text, at(p.points[0]), cv::FONT_HERSHEY_SIMPLEX, 0.5 * p.size * s, c,
                    std::max(1, cvRound(s + 0.4)), cv::LINE_AA);
      break;
  }
}

void drawDetections(cv::Mat& bgr, const Model& model, const std::vector<Match>& matches, unsigned flags,
                    const Camera* camera, int thickness) {
  if (bgr.channels() == 1) cv::cvtColor(bgr, bgr, cv::COLOR_GRAY2BGR);
  for (const Match& m : matches) {
    const std::string name = m.object_id >= 0 && m.object_id < static_cast<int>(model.objects.size())
                                 ? model.objects[m.object_id].name : std::string("?");
    const Pose pose = estimatePose(model, m, camera);
    for (const DrawPrimitive& p : detectionPrimitives(&model, m, name, &pose, camera ? camera : &model.camera, flags, thickness))
      renderPrimitive(bgr, p);
  }
}

}  // namespace dtt
