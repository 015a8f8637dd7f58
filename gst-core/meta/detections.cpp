#include "dtt/gst/detections.hpp"

namespace dtt::gst {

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
  const DetectionRecord r = makeRecord(model, m, pose);
  DttDetection d{};
  const bool known_object = m.object_id >= 0 && m.object_id < static_cast<int>(model.objects.size());
  d.object = known_object ? model.objects[m.object_id].name.c_str() : "?";
  d.object_id = m.object_id;
  d.score = r.score;
  d.confidence = r.score / 100.0;
  d.x = m.box.x;
  d.y = m.box.y;
  d.width = m.box.width;
  d.height = m.box.height;
  d.template_id = r.template_id;
  d.view_id = r.view_id;
  d.rotation = r.rotation;
  d.scale = r.scale;
  d.origin_x = m.x;
  d.origin_y = m.y;
  d.from_dtt = TRUE;
  d.has_pose = r.pose.valid;
  for (int i = 0; i < 9; ++i) d.R[i] = r.pose.R.val[i];
  for (int i = 0; i < 3; ++i) d.t[i] = r.pose.t[i];
  return d;
}

void attachMatches(GstBuffer* buffer, const Model& model, const std::vector<Match>& matches, guint width,
                   guint height, const std::vector<size_t>* keep) {
  const size_t n = keep ? keep->size() : matches.size();
  for (size_t k = 0; k < n; ++k) {
    const Match& m = matches[keep ? (*keep)[k] : k];
    const Pose pose = estimatePose(model, m);
    const DttDetection d = fromMatch(model, m, &pose);
    dtt_buffer_add_detection(buffer, &d, width, height);
  }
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

DetectionRecord toRecord(const DttDetection& d) {
  DetectionRecord r;
  r.object = d.object ? d.object : "?";
  r.score = static_cast<float>(d.score);
  r.box = cv::Rect2d(d.x, d.y, d.width, d.height);
  r.template_id = d.template_id;
  r.rotation = static_cast<float>(d.rotation);
  r.scale = static_cast<float>(d.scale);
  r.view_id = d.view_id;
  if (d.has_pose) {
    r.pose.valid = true;
    for (int i = 0; i < 9; ++i) r.pose.R.val[i] = d.R[i];
    for (int i = 0; i < 3; ++i) r.pose.t[i] = d.t[i];
  }
  return r;
}

}  // namespace dtt::gst
