#include "dtt/detection_json.hpp"

#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

double round1(double v) { return std::round(v * 10.0) / 10.0; }
double roundTo(double v, double unit) { return std::round(v / unit) * unit; }
// Whole pixels print as integers.
nlohmann::json pixel(double v) { return v == std::floor(v) ? nlohmann::json(static_cast<int64_t>(v)) : nlohmann::json(v); }

// j[key] when it has the type `ok` checks, else throws naming the key.
const nlohmann::json& field(const nlohmann::json& j, const char* key, bool (nlohmann::json::*ok)() const noexcept,
                            const char* what) {
  if (!j.contains(key) || !(j[key].*ok)()) throw std::runtime_error(std::string("detection \"") + key + "\" " + what);
  return j[key];
}
// `n` numbers from the array j[key], or throws naming `name`, the field they belong to.
void numbers(const nlohmann::json& j, const char* key, size_t n, double* out, const char* name, const char* what) {
  const std::string err = std::string("detection \"") + name + "\" ";
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != n) throw std::runtime_error(err + what);
  for (size_t i = 0; i < n; ++i) {
    if (!j[key][i].is_number()) throw std::runtime_error(err + "must hold numbers only");
    out[i] = j[key][i].get<double>();
  }
}

}  // namespace

DetectionRecord makeRecord(const Model& model, const Match& m, const Pose* pose, bool contour) {
  DetectionRecord r;
  r.object = m.object_id >= 0 && m.object_id < static_cast<int>(model.objects.size())
                 ? model.objects[m.object_id].name : std::string("?");
  r.score = m.score;
  r.box = cv::Rect2d(m.box);
  r.template_id = m.template_id;
  if (m.template_id >= 0 && m.template_id < static_cast<int>(model.templates.size())) {
    const Template& t = model.templates[m.template_id];
    r.rotation = t.rotation;
    r.scale = t.scale;
    r.view_id = t.view_id;
  }
  if (pose && pose->valid) r.pose = *pose;
  r.has_rbox = m.rbox.size.width > 0 || m.rbox.size.height > 0;
  r.rbox = m.rbox;
  r.placed = m.placed;
  if (m.placed) {
    r.placement = cv::Point2d(m.placement.x, m.placement.y);
    // A placement knows the part's turn and size better than the template grid does.
    r.rotation = static_cast<float>(m.placement.angle);
    r.scale = static_cast<float>(m.placement.scale);
  }
  r.refined = m.refined;
  r.fit = m.fit;
  if (contour) r.contour = matchContour(model, m);
  return r;
}

nlohmann::json toJson(const DetectionRecord& r) {
  const double angle_unit = r.refined ? 0.001 : 0.1, scale_unit = r.refined ? 1e-5 : 1e-3;
  nlohmann::json j = {{"object", r.object}, {"score", round1(r.score)}, {"template_id", r.template_id},
                      {"rotation", roundTo(r.rotation, angle_unit)}, {"scale", roundTo(r.scale, scale_unit)},
                      {"view_id", r.view_id}};
  j["box"] = {pixel(r.box.x), pixel(r.box.y), pixel(r.box.width), pixel(r.box.height)};
  if (r.has_rbox)
    j["rbox"] = {roundTo(r.rbox.center.x, 1e-3), roundTo(r.rbox.center.y, 1e-3), roundTo(r.rbox.size.width, 1e-3),
                 roundTo(r.rbox.size.height, 1e-3), roundTo(r.rbox.angle, 1e-3)};
  if (r.placed) j["placement"] = {roundTo(r.placement.x, 1e-3), roundTo(r.placement.y, 1e-3)};
  if (r.refined) {
    j["refined"] = true;
    j["fit"] = roundTo(r.fit, 1e-3);
  }
  if (!r.contour.empty()) {
    nlohmann::json c = nlohmann::json::array();
    for (const cv::Point2f& p : r.contour) c.push_back({roundTo(p.x, 0.01), roundTo(p.y, 0.01)});
    j["contour"] = std::move(c);
  }
  if (r.pose.valid)
    j["pose"] = {{"R", std::vector<double>(r.pose.R.val, r.pose.R.val + 9)},
                 {"t", std::vector<double>(r.pose.t.val, r.pose.t.val + 3)}};
  return j;
}

DetectionRecord recordFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::runtime_error("a detection must be a JSON object");
  DetectionRecord r;
  r.object = field(j, "object", &nlohmann::json::is_string, "must be a string").get<std::string>();
  r.score = field(j, "score", &nlohmann::json::is_number, "must be a number").get<float>();
  double b[4];
  numbers(j, "box", 4, b, "box", "must be [x, y, w, h]");
  r.box = cv::Rect2d(b[0], b[1], b[2], b[3]);
  // The template fields are optional (other detectors' records lack them), but typed when given.
  if (j.contains("template_id"))
    r.template_id = field(j, "template_id", &nlohmann::json::is_number_integer, "must be an integer").get<int>();
  if (j.contains("view_id"))
    r.view_id = field(j, "view_id", &nlohmann::json::is_number_integer, "must be an integer").get<int>();
  if (j.contains("rotation")) r.rotation = field(j, "rotation", &nlohmann::json::is_number, "must be a number").get<float>();
  if (j.contains("scale")) r.scale = field(j, "scale", &nlohmann::json::is_number, "must be a number").get<float>();
  if (j.contains("pose")) {
    const char* shape = "must be {\"R\": [9 numbers], \"t\": [3 numbers]}";
    const auto& p = field(j, "pose", &nlohmann::json::is_object, shape);
    numbers(p, "R", 9, r.pose.R.val, "pose", shape);
    numbers(p, "t", 3, r.pose.t.val, "pose", shape);
    r.pose.valid = true;
  }
  if (j.contains("rbox")) {
    double q[5];
    numbers(j, "rbox", 5, q, "rbox", "must be [cx, cy, w, h, angle]");
    r.rbox = cv::RotatedRect(cv::Point2f(static_cast<float>(q[0]), static_cast<float>(q[1])),
                             cv::Size2f(static_cast<float>(q[2]), static_cast<float>(q[3])), static_cast<float>(q[4]));
    r.has_rbox = true;
  }
  if (j.contains("placement")) {
    double q[2];
    numbers(j, "placement", 2, q, "placement", "must be [x, y]");
    r.placement = cv::Point2d(q[0], q[1]);
    r.placed = true;
  }
  if (j.contains("refined"))
    r.refined = field(j, "refined", &nlohmann::json::is_boolean, "must be true or false").get<bool>();
  if (j.contains("fit")) r.fit = field(j, "fit", &nlohmann::json::is_number, "must be a number").get<float>();
  if (j.contains("contour")) {
    const auto& c = field(j, "contour", &nlohmann::json::is_array, "must be [[x, y], ...]");
    for (const auto& p : c) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        throw std::runtime_error("detection \"contour\" must be [[x, y], ...]");
      r.contour.emplace_back(p[0].get<float>(), p[1].get<float>());
    }
  }
  return r;
}

}  // namespace dtt
