#include "dtt/gst/detection_meta.h"

#include <algorithm>
#include <cmath>

namespace {

// Reads `n` doubles from an array field; FALSE when absent or malformed.
gboolean readDoubles(const GstStructure* s, const char* field, gdouble* out, guint n) {
  const GValue* v = gst_structure_get_value(s, field);
  if (!v || !GST_VALUE_HOLDS_ARRAY(v) || gst_value_array_get_size(v) != n) return FALSE;
  for (guint i = 0; i < n; ++i) {
    const GValue* e = gst_value_array_get_value(v, i);
    if (!G_VALUE_HOLDS_DOUBLE(e)) return FALSE;
    out[i] = g_value_get_double(e);
  }
  return TRUE;
}

void setDoubles(GstStructure* s, const char* field, const gdouble* in, guint n) {
  GValue arr = G_VALUE_INIT;
  gst_value_array_init(&arr, n);
  for (guint i = 0; i < n; ++i) {
    GValue e = G_VALUE_INIT;
    g_value_init(&e, G_TYPE_DOUBLE);
    g_value_set_double(&e, in[i]);
    gst_value_array_append_and_take_value(&arr, &e);
  }
  gst_structure_take_value(s, field, &arr);
}

gboolean storeDetection(GstMeta* meta, gpointer user_data) {
  auto* state = static_cast<std::pair<DttDetection*, std::pair<guint, guint>>*>(user_data);
  if (meta->info->api != GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE) return TRUE;
  guint& count = state->second.first;
  if (state->first && count < state->second.second)
    dtt_detection_from_roi(reinterpret_cast<GstVideoRegionOfInterestMeta*>(meta), &state->first[count]);
  ++count;
  return TRUE;
}

}  // namespace

extern "C" {

void dtt_detection_from_roi(GstVideoRegionOfInterestMeta* roi, DttDetection* out) {
  DttDetection d{};
  d.meta = roi;
  d.object = g_quark_to_string(roi->roi_type);
  d.object_id = -1;
  d.template_id = -1;
  d.scale = 1.0;
  d.x = static_cast<gint>(roi->x);
  d.y = static_cast<gint>(roi->y);
  d.width = static_cast<gint>(roi->w);
  d.height = static_cast<gint>(roi->h);
  if (GstStructure* det = gst_video_region_of_interest_meta_get_param(roi, DTT_DETECTION_STRUCTURE)) {
    gst_structure_get_double(det, "confidence", &d.confidence);
    gst_structure_get_int(det, "label_id", &d.object_id);
    d.score = d.confidence * 100.0;
  }
  if (GstStructure* s = gst_video_region_of_interest_meta_get_param(roi, DTT_DTT_STRUCTURE)) {
    d.from_dtt = TRUE;
    gst_structure_get_double(s, "score", &d.score);
    d.confidence = d.score / 100.0;
    gst_structure_get_int(s, "object-id", &d.object_id);
    gst_structure_get_int(s, "template-id", &d.template_id);
    gst_structure_get_int(s, "view-id", &d.view_id);
    gst_structure_get_double(s, "rotation", &d.rotation);
    gst_structure_get_double(s, "scale", &d.scale);
    gst_structure_get_int(s, "origin-x", &d.origin_x);
    gst_structure_get_int(s, "origin-y", &d.origin_y);
    gst_structure_get_int(s, "box-x", &d.x);
    gst_structure_get_int(s, "box-y", &d.y);
    gst_structure_get_int(s, "box-width", &d.width);
    gst_structure_get_int(s, "box-height", &d.height);
    d.has_pose = readDoubles(s, "pose-R", d.R, 9) && readDoubles(s, "pose-t", d.t, 3);
  }
  *out = d;
}

guint dtt_buffer_get_detections(GstBuffer* buffer, DttDetection* out, guint max) {
  std::pair<DttDetection*, std::pair<guint, guint>> state{out, {0u, max}};
  gst_buffer_foreach_meta(buffer, [](GstBuffer*, GstMeta** meta, gpointer ud) { return storeDetection(*meta, ud); },
                          &state);
  return state.second.first;
}

GstVideoRegionOfInterestMeta* dtt_buffer_add_detection(GstBuffer* buffer, const DttDetection* d,
                                                       guint frame_width, guint frame_height) {
  g_return_val_if_fail(gst_buffer_is_writable(buffer), nullptr);
  g_return_val_if_fail(d != nullptr && d->object != nullptr, nullptr);
  const gint fw = static_cast<gint>(frame_width), fh = static_cast<gint>(frame_height);
  const gint x0 = std::clamp(d->x, 0, fw), y0 = std::clamp(d->y, 0, fh);
  const gint x1 = std::clamp(d->x + d->width, 0, fw), y1 = std::clamp(d->y + d->height, 0, fh);
  GstVideoRegionOfInterestMeta* roi = gst_buffer_add_video_region_of_interest_meta(
      buffer, d->object, static_cast<guint>(x0), static_cast<guint>(y0), static_cast<guint>(x1 - x0),
      static_cast<guint>(y1 - y0));
  const double nx = fw > 0 ? 1.0 / fw : 0.0, ny = fh > 0 ? 1.0 / fh : 0.0;
  gst_video_region_of_interest_meta_add_param(
      roi, gst_structure_new(DTT_DETECTION_STRUCTURE, "label", G_TYPE_STRING, d->object, "label_id", G_TYPE_INT,
                             d->object_id, "confidence", G_TYPE_DOUBLE, std::clamp(d->score / 100.0, 0.0, 1.0),
                             "x_min", G_TYPE_DOUBLE, x0 * nx, "y_min", G_TYPE_DOUBLE, y0 * ny, "x_max",
                             G_TYPE_DOUBLE, x1 * nx, "y_max", G_TYPE_DOUBLE, y1 * ny, nullptr));
  GstStructure* s = gst_structure_new(
      DTT_DTT_STRUCTURE, "score", G_TYPE_DOUBLE, d->score, "object-id", G_TYPE_INT, d->object_id, "template-id",
      G_TYPE_INT, d->template_id, "view-id", G_TYPE_INT, d->view_id, "rotation", G_TYPE_DOUBLE, d->rotation,
      "scale", G_TYPE_DOUBLE, d->scale, "origin-x", G_TYPE_INT, d->origin_x, "origin-y", G_TYPE_INT, d->origin_y,
      "box-x", G_TYPE_INT, d->x, "box-y", G_TYPE_INT, d->y, "box-width", G_TYPE_INT, d->width, "box-height",
      G_TYPE_INT, d->height, nullptr);
  if (d->has_pose) {
    setDoubles(s, "pose-R", d->R, 9);
    setDoubles(s, "pose-t", d->t, 3);
  }
  gst_video_region_of_interest_meta_add_param(roi, s);
  return roi;
}

}  // extern "C"
