#include "dtt/detection_json.hpp"

#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

double round1(double v) { return std::round(v * 10.0) / 10.0; }

// j[key] as a number, or throws naming the key.
double number(const nlohmann::json& j, const char* key, const char* what) {
  if (!j.is_number()) throw std::runtime_error(std::string("detection \"") + key + "\" " + what);
  return j.get<double>();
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
  nlohmann::json j;
  j["object"] = r.object;
  j["score"] = round1(r.score);
  // Whole pixels print as integers, as they always have.
  auto px = [](double v) { return v == std::floor(v) && std::abs(v) < 1e9 ? nlohmann::json(static_cast<int64_t>(v))
                                                                           : nlohmann::json(v); };
  j["box"] = {px(r.box.x), px(r.box.y), px(r.box.width), px(r.box.height)};
  j["template_id"] = r.template_id;
  j["rotation"] = round1(r.rotation);
  j["scale"] = std::round(r.scale * 1000.0) / 1000.0;
  j["view_id"] = r.view_id;
  if (r.pose.valid) {
    nlohmann::json R = nlohmann::json::array(), t = nlohmann::json::array();
    for (int i = 0; i < 9; ++i) R.push_back(r.pose.R.val[i]);
    for (int i = 0; i < 3; ++i) t.push_back(r.pose.t[i]);
    j["pose"] = {{"R", R}, {"t", t}};
  }
  return j;
}

DetectionRecord recordFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::runtime_error("a detection must be a JSON object");
  DetectionRecord r;
  if (!j.contains("object") || !j["object"].is_string()) throw std::runtime_error("detection lacks \"object\"");
  r.object = j["object"].get<std::string>();
  if (!j.contains("score") || !j["score"].is_number()) throw std::runtime_error("detection lacks a numeric \"score\"");
  r.score = j["score"].get<float>();
  if (!j.contains("box") || !j["box"].is_array() || j["box"].size() != 4)
    throw std::runtime_error("detection \"box\" must be [x, y, w, h]");
  double b[4];
  for (int i = 0; i < 4; ++i) b[i] = number(j["box"][i], "box", "must hold numbers");
  r.box = cv::Rect2d(b[0], b[1], b[2], b[3]);
  // The template fields are optional (other detectors' records lack them), but typed when given.
  if (j.contains("template_id")) {
    if (!j["template_id"].is_number_integer()) throw std::runtime_error("detection \"template_id\" must be an integer");
    r.template_id = j["template_id"].get<int>();
  }
  if (j.contains("view_id")) {
    if (!j["view_id"].is_number_integer()) throw std::runtime_error("detection \"view_id\" must be an integer");
    r.view_id = j["view_id"].get<int>();
  }
  if (j.contains("rotation")) r.rotation = static_cast<float>(number(j["rotation"], "rotation", "must be a number"));
  if (j.contains("scale")) r.scale = static_cast<float>(number(j["scale"], "scale", "must be a number"));
  if (j.contains("pose")) {
    const auto& p = j["pose"];
    if (!p.is_object() || !p.contains("R") || !p.contains("t") || !p["R"].is_array() || p["R"].size() != 9 ||
        !p["t"].is_array() || p["t"].size() != 3)
      throw std::runtime_error("detection \"pose\" must be {\"R\": [9 numbers], \"t\": [3 numbers]}");
    for (int i = 0; i < 9; ++i) r.pose.R.val[i] = number(p["R"][i], "pose", "must hold numbers only");
    for (int i = 0; i < 3; ++i) r.pose.t[i] = number(p["t"][i], "pose", "must hold numbers only");
    r.pose.valid = true;
  }
  return r;
}

}  // namespace dtt
