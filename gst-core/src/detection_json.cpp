#include "dtt/detection_json.hpp"

#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

double round1(double v) { return std::round(v * 10.0) / 10.0; }

}  // namespace

nlohmann::json detectionToJson(const Model& model, const Match& m, const Pose* pose) {
  nlohmann::json j;
  const Template* t = (m.template_id >= 0 && m.template_id < static_cast<int>(model.templates.size()))
                          ? &model.templates[m.template_id] : nullptr;
  j["object"] = (m.object_id >= 0 && m.object_id < static_cast<int>(model.objects.size()))
                    ? model.objects[m.object_id].name : std::string("?");
  j["score"] = round1(m.score);
  j["box"] = {m.box.x, m.box.y, m.box.width, m.box.height};
  j["template_id"] = m.template_id;
  j["rotation"] = t ? round1(t->rotation) : 0.0;
  j["scale"] = t ? std::round(t->scale * 1000.0) / 1000.0 : 1.0;
  j["view_id"] = t ? t->view_id : 0;
  if (pose && pose->valid) {
    nlohmann::json R = nlohmann::json::array(), tt = nlohmann::json::array();
    for (int i = 0; i < 9; ++i) R.push_back(pose->R.val[i]);
    for (int i = 0; i < 3; ++i) tt.push_back(pose->t[i]);
    j["pose"] = {{"R", R}, {"t", tt}};
  }
  return j;
}

DetectionRecord detectionFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::runtime_error("a detection must be a JSON object");
  DetectionRecord d;
  if (!j.contains("object") || !j["object"].is_string()) throw std::runtime_error("detection lacks \"object\"");
  d.object = j["object"].get<std::string>();
  if (!j.contains("score") || !j["score"].is_number()) throw std::runtime_error("detection lacks a numeric \"score\"");
  d.score = j["score"].get<float>();
  if (!j.contains("box") || !j["box"].is_array() || j["box"].size() != 4)
    throw std::runtime_error("detection \"box\" must be [x, y, w, h]");
  for (const auto& v : j["box"])
    if (!v.is_number()) throw std::runtime_error("detection \"box\" must hold numbers");
  d.box = cv::Rect2d(j["box"][0].get<double>(), j["box"][1].get<double>(), j["box"][2].get<double>(),
                     j["box"][3].get<double>());
  if (j.contains("template_id") && j["template_id"].is_number_integer()) d.template_id = j["template_id"].get<int>();
  if (j.contains("rotation") && j["rotation"].is_number()) d.rotation = j["rotation"].get<float>();
  if (j.contains("scale") && j["scale"].is_number()) d.scale = j["scale"].get<float>();
  if (j.contains("pose")) {
    const auto& p = j["pose"];
    if (!p.is_object() || !p.contains("R") || !p.contains("t") || !p["R"].is_array() || p["R"].size() != 9 ||
        !p["t"].is_array() || p["t"].size() != 3)
      throw std::runtime_error("detection \"pose\" must be {\"R\": [9 numbers], \"t\": [3 numbers]}");
    for (int i = 0; i < 12; ++i)
      if (!(i < 9 ? p["R"][i] : p["t"][i - 9]).is_number())
        throw std::runtime_error("detection \"pose\" must hold numbers only");
    for (int i = 0; i < 9; ++i) d.pose.R.val[i] = p["R"][i].get<double>();
    for (int i = 0; i < 3; ++i) d.pose.t[i] = p["t"][i].get<double>();
    d.pose.valid = true;
  }
  return d;
}

}  // namespace dtt
