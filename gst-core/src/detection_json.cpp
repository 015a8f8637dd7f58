#include "dtt/detection_json.hpp"

#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

double round1(double v) { return std::round(v * 10.0) / 10.0; }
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

DetectionRecord makeRecord(const Model& model, const Match& m, const Pose* pose) {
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
  return r;
}

nlohmann::json toJson(const DetectionRecord& r) {
  nlohmann::json j = {{"object", r.object}, {"score", round1(r.score)}, {"template_id", r.template_id},
                      {"rotation", round1(r.rotation)}, {"scale", std::round(r.scale * 1000.0) / 1000.0},
                      {"view_id", r.view_id}};
  j["box"] = {pixel(r.box.x), pixel(r.box.y), pixel(r.box.width), pixel(r.box.height)};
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
  return r;
}

}  // namespace dtt
