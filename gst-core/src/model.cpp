#include "dtt/model.hpp"

#include "dtt/cascade.hpp"
#include "dtt/shape.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace dtt {

std::string Params::validate() const {
  std::ostringstream e;
  if (T.empty() || T.size() > static_cast<size_t>(kMaxLevels))
    e << "pyramid levels must be 1.." << kMaxLevels << " (got " << T.size() << ")";
  for (int t : T)
    if (t < 1 || t > 16) { e << "spreading T must be 1..16 (got " << t << ")"; break; }
  if (!(weak_threshold >= 0)) e << "weak threshold must be >= 0";
  if (!(strong_threshold >= 0)) e << "strong threshold must be >= 0";
  if (vote_min < 1 || vote_min > 9) e << "vote count must be 1..9 (got " << vote_min << ")";
  if (blur_ksize < 0 || blur_ksize > 31) e << "blur kernel must be 0..31 (got " << blur_ksize << ")";
  return e.str();
}

namespace {

// `s` without the spaces and tabs around it.
std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

bool Params::parseSpreading(const std::string& text, std::vector<int>& out) {
  std::vector<int> v;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) {
    part = trimmed(part);
    if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos || part.size() > 6) return false;
    v.push_back(std::stoi(part));
  }
  if (v.empty() || (!text.empty() && text.back() == ',')) return false;
  out = v;
  return true;
}

std::string Params::spreadingText() const {
  std::string s;
  for (size_t i = 0; i < T.size(); ++i) s += (i ? "," : "") + std::to_string(T[i]);
  return s;
}

bool Model::objectIds(const std::string& names, std::vector<int>& ids, std::string& error) const {
  std::vector<int> out;
  std::stringstream in(names);
  std::string name;
  while (std::getline(in, name, ',')) {
    name = trimmed(name);
    if (name.empty()) continue;
    const int id = findObject(name);
    if (id < 0) {
      error = "the model has no object \"" + name + "\"";
      return false;
    }
    out.push_back(id);
  }
  ids = out;
  return true;
}

int Model::findObject(const std::string& name) const {
  for (size_t i = 0; i < objects.size(); ++i)
    if (objects[i].name == name) return static_cast<int>(i);
  return -1;
}

int Model::addObject(const std::string& name, const std::string& source) {
  int id = findObject(name);
  if (id >= 0) return id;
  objects.push_back({name, source});
  return static_cast<int>(objects.size()) - 1;
}

int Model::addTemplate(Template t) {
  t.id = static_cast<int>(templates.size());
  templates.push_back(std::move(t));
  if (!calibration.empty()) calibration.emplace_back();  // uncalibrated until recalibrated
  return templates.back().id;
}

int Model::templateCount(int object_id) const {
  int n = 0;
  for (const Template& t : templates) n += t.object_id == object_id;
  return n;
}

Pose estimatePose(const Model& model, const Match& m, const Camera* camera) {
  Pose p;
  if (m.template_id < 0 || m.template_id >= static_cast<int>(model.templates.size())) return p;
  const Template& t = model.templates[m.template_id];
  const Camera& cam = camera ? *camera : model.camera;
  if (!t.pose.valid || !cam.valid || cam.fx <= 0 || cam.fy <= 0) return p;
  // The template saw the object along the ray through its own translation; the match sees it
  // along the ray through the anchor. Turn the template's pose from the one ray onto the other
  // (for off-centre matches this is the viewing-angle correction) and keep its distance.
  const double u = m.x + t.anchor.x, v = m.y + t.anchor.y;
  const cv::Vec3d to = cv::normalize(cv::Vec3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0));
  const double dist = cv::norm(t.pose.t);
  if (!(dist > 0)) return p;
  const cv::Vec3d from = t.pose.t / dist;
  const cv::Vec3d axis = from.cross(to);
  const double s = cv::norm(axis), c = from.dot(to);
  cv::Matx33d turn = cv::Matx33d::eye();
  if (s > 1e-12) {
    const cv::Vec3d k = axis / s;
    const cv::Matx33d K(0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0);
    turn = cv::Matx33d::eye() + s * K + (1 - c) * K * K;  // Rodrigues
  }
  p.valid = true;
  p.R = turn * t.pose.R;
  p.t = to * dist;
  return p;
}

std::string validateCalibration(const Model& m) {
  if (m.calibration.empty()) return {};
  if (m.calibration.size() != m.templates.size())
    return "calibration: " + std::to_string(m.calibration.size()) + " entries for " + std::to_string(m.templates.size()) +
           " templates";
  for (size_t i = 0; i < m.calibration.size(); ++i) {
    const ScoreCalibration& c = m.calibration[i];
    if (!(c.a > 0 && std::isfinite(c.a) && std::isfinite(c.b)))
      return "calibration of template " + std::to_string(i) + ": the scale must be positive and both numbers finite";
  }
  return {};
}

std::string validateModel(const Model& m) {
  if (const std::string e = m.params.validate(); !e.empty()) return "parameters: " + e;
  for (size_t i = 0; i < m.objects.size(); ++i)
    if (m.objects[i].name.empty()) return "object " + std::to_string(i) + " has no name";
  const size_t levels = m.params.T.size();
  for (size_t i = 0; i < m.templates.size(); ++i) {
    const Template& t = m.templates[i];
    const std::string where = "template " + std::to_string(i) + ": ";
    if (t.id != static_cast<int>(i)) return where + "its id is " + std::to_string(t.id);
    if (t.object_id < 0 || t.object_id >= static_cast<int>(m.objects.size()))
      return where + "it names object " + std::to_string(t.object_id) + " of " + std::to_string(m.objects.size());
    // Boxes and samples are offsets from the template's origin in a frame; anything beyond a
    // million pixels is damage (and would overflow the int arithmetic of box tests).
    constexpr int kMaxOffset = 1 << 20;
    if (std::abs(t.box.x) > kMaxOffset || std::abs(t.box.y) > kMaxOffset || t.box.width < 0 || t.box.height < 0 ||
        t.box.width > kMaxOffset || t.box.height > kMaxOffset)
      return where + "its object box is out of range";
    if (t.levels.size() != levels)
      return where + "it has " + std::to_string(t.levels.size()) + " pyramid levels, the parameters " +
             std::to_string(levels);
    for (size_t l = 0; l < t.levels.size(); ++l) {
      const TemplateLevel& tl = t.levels[l];
      if (tl.width < 1 || tl.height < 1 || tl.width > 32767 || tl.height > 32767)
        return where + "level " + std::to_string(l) + " has a bad size";
      for (const Feature& f : tl.features)
        if (f.label >= kNumOrientations || f.x < 0 || f.y < 0 || f.x >= tl.width || f.y >= tl.height)
          return where + "level " + std::to_string(l) + " has a feature outside the template";
    }
    if (t.colors.size() > kMaxColorSamplesPerTemplate)
      return where + std::to_string(t.colors.size()) + " colour samples, at most " +
             std::to_string(kMaxColorSamplesPerTemplate);
    for (const ColorSample& c : t.colors) {
      if (c.color == 0 || (c.color & (c.color - 1))) return where + "a colour sample has a bad colour class";
      if (!t.box.contains(cv::Point(c.x, c.y))) return where + "a colour sample lies outside the object's box";
    }
  }
  if (std::string e = validateCascades(m); !e.empty()) return e;
  if (std::string e = validateCalibration(m); !e.empty()) return e;
  if (std::string e = validateShapes(m); !e.empty()) return e;
  return {};
}

}  // namespace dtt
