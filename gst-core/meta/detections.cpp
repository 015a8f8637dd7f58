#include "dtt/gst/detections.hpp"

#include <cmath>

namespace dtt::gst {
namespace {

double round1(double v) { return std::round(v * 10.0) / 10.0; }

}  // namespace

std::vector<DttDetection> detections(GstBuffer* buffer) {
  std::vector<DttDetection> out(dtt_buffer_get_detections(buffer, nullptr, 0));
  if (!out.empty()) dtt_buffer_get_detections(buffer, out.data(), static_cast<guint>(out.size()));
  return out;
}

std::vector<DttDetection> dttDetections(GstBuffer* buffer) {
  std::vector<DttDetection> all = detections(buffer), out;
  for (const DttDetection& d : all)
    if (d.from_dtt) out.push_back(d);
  return out;
}

DttDetection fromMatch(const Model& model, const Match& m, const Pose* pose) {
  DttDetection d{};
  const bool known_object = m.object_id >= 0 && m.object_id < static_cast<int>(model.objects.size());
  d.object = known_object ? model.objects[m.object_id].name.c_str() : "?";
  d.object_id = m.object_id;
  d.score = m.score;
  d.confidence = m.score / 100.0;
  d.x = m.box.x;
  d.y = m.box.y;
  d.width = m.box.width;
  d.height = m.box.height;
  d.template_id = m.template_id;
  d.origin_x = m.x;
  d.origin_y = m.y;
  d.scale = 1.0;
  d.from_dtt = TRUE;
  if (m.template_id >= 0 && m.template_id < static_cast<int>(model.templates.size())) {
    const Template& t = model.templates[m.template_id];
    d.view_id = t.view_id;
    d.rotation = t.rotation;
    d.scale = t.scale;
  }
  if (pose && pose->valid) {
    d.has_pose = TRUE;
    for (int i = 0; i < 9; ++i) d.R[i] = pose->R.val[i];
    for (int i = 0; i < 3; ++i) d.t[i] = pose->t[i];
  }
  return d;
}

Match toMatch(const DttDetection& d) {
  Match m;
  m.x = d.origin_x;
  m.y = d.origin_y;
  m.score = static_cast<float>(d.score);
  m.template_id = d.template_id;
  m.object_id = d.object_id;
  m.box = cv::Rect(d.x, d.y, d.width, d.height);
  return m;
}

nlohmann::json toJson(const DttDetection& d) {
  // Field order and rounding follow dtt::detectionToJson (the tests compare both).
  nlohmann::json j;
  j["object"] = d.object ? d.object : "?";
  j["score"] = round1(d.score);
  j["box"] = {d.x, d.y, d.width, d.height};
  j["template_id"] = d.template_id;
  j["rotation"] = round1(static_cast<float>(d.rotation));
  j["scale"] = std::round(static_cast<float>(d.scale) * 1000.0) / 1000.0;
  j["view_id"] = d.view_id;
  if (d.has_pose) {
    nlohmann::json R = nlohmann::json::array(), t = nlohmann::json::array();
    for (int i = 0; i < 9; ++i) R.push_back(d.R[i]);
    for (int i = 0; i < 3; ++i) t.push_back(d.t[i]);
    j["pose"] = {{"R", R}, {"t", t}};
  }
  return j;
}

}  // namespace dtt::gst
