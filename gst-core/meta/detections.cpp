#include "dtt/gst/detections.hpp"

#include <algorithm>
#include <cstdint>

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
  d.has_rbox = r.has_rbox;
  d.rbox[0] = r.rbox.center.x;
  d.rbox[1] = r.rbox.center.y;
  d.rbox[2] = r.rbox.size.width;
  d.rbox[3] = r.rbox.size.height;
  d.rbox[4] = r.rbox.angle;
  d.placed = r.placed;
  d.placement_x = r.placement.x;
  d.placement_y = r.placement.y;
  d.refined = r.refined;
  d.fit = r.fit;
  return d;
}

void attachMatches(GstBuffer* buffer, const Model& model, const std::vector<Match>& matches, guint width,
                   guint height, const std::vector<size_t>* keep, bool contour) {
  const size_t n = keep ? keep->size() : matches.size();
  // Ids by index in `matches`: a detection that NMS keeps has the same id whether dttnms got the
  // raw matches or removed the ROIs of attached ones.
  const gint first_id = dtt_buffer_next_roi_id(buffer);
  for (size_t k = 0; k < n; ++k) {
    const size_t index = keep ? (*keep)[k] : k;
    const Match& m = matches[index];
    const Pose pose = estimatePose(model, m);
    const DttDetection d = fromMatch(model, m, &pose);
    const gint id = static_cast<gint>(std::min<int64_t>(first_id + static_cast<int64_t>(index), G_MAXINT));
    GstVideoRegionOfInterestMeta* roi = dtt_buffer_add_detection_with_id(buffer, &d, width, height, id);
    if (contour && roi) {
      std::vector<float> xy;
      for (const cv::Point2f& p : matchContour(model, m)) {
        xy.push_back(p.x);
        xy.push_back(p.y);
      }
      dtt_detection_set_contour(roi, xy.data(), static_cast<guint>(xy.size() / 2));
    }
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
  if (d.has_rbox)
    m.rbox = cv::RotatedRect(cv::Point2f(static_cast<float>(d.rbox[0]), static_cast<float>(d.rbox[1])),
                             cv::Size2f(static_cast<float>(d.rbox[2]), static_cast<float>(d.rbox[3])),
                             static_cast<float>(d.rbox[4]));
  else
    m.rbox = cv::RotatedRect(cv::Point2f(d.x + d.width * 0.5f, d.y + d.height * 0.5f),
                             cv::Size2f(static_cast<float>(d.width), static_cast<float>(d.height)), 0.0f);
  m.placed = d.placed;
  m.placement = Similarity2D{d.placement_x, d.placement_y, d.rotation, d.scale};
  m.refined = d.refined;
  m.fit = static_cast<float>(d.fit);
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
  const Match m = toMatch(d);
  r.has_rbox = d.has_rbox;
  r.rbox = m.rbox;
  r.placed = d.placed;
  r.placement = cv::Point2d(d.placement_x, d.placement_y);
  r.refined = d.refined;
  r.fit = m.fit;
  const guint n = dtt_detection_get_contour(&d, nullptr, 0);
  if (n > 0) {
    std::vector<float> xy(2 * n);
    dtt_detection_get_contour(&d, xy.data(), n);
    for (guint i = 0; i < n; ++i) r.contour.emplace_back(xy[2 * i], xy[2 * i + 1]);
  }
  return r;
}

}  // namespace dtt::gst
