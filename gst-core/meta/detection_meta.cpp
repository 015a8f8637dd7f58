#include "dtt/gst/detection_meta.h"

#include <algorithm>
#include <cmath>

namespace {

// Field names as quarks, interned once: the string forms take GLib's global quark lock on every
// field of every detection, which dominated attaching and reading hundreds of them per frame.
struct Quarks {
  GQuark detection, dtt, label, label_id, confidence, x_min, y_min, x_max, y_max, score, object_id, template_id,
      view_id, rotation, scale, origin_x, origin_y, box_x, box_y, box_width, box_height, pose_R, pose_t, rbox,
      placement, refined, fit, contour;
};
const Quarks& quarks() {
  static const Quarks q = {
      g_quark_from_static_string(DTT_DETECTION_STRUCTURE), g_quark_from_static_string(DTT_DTT_STRUCTURE),
      g_quark_from_static_string("label"), g_quark_from_static_string("label_id"),
      g_quark_from_static_string("confidence"), g_quark_from_static_string("x_min"),
      g_quark_from_static_string("y_min"), g_quark_from_static_string("x_max"), g_quark_from_static_string("y_max"),
      g_quark_from_static_string("score"), g_quark_from_static_string("object-id"),
      g_quark_from_static_string("template-id"), g_quark_from_static_string("view-id"),
      g_quark_from_static_string("rotation"), g_quark_from_static_string("scale"),
      g_quark_from_static_string("origin-x"), g_quark_from_static_string("origin-y"),
      g_quark_from_static_string("box-x"), g_quark_from_static_string("box-y"),
      g_quark_from_static_string("box-width"), g_quark_from_static_string("box-height"),
      g_quark_from_static_string("pose-R"), g_quark_from_static_string("pose-t"),
      g_quark_from_static_string("rbox"), g_quark_from_static_string("placement"),
      g_quark_from_static_string("refined"), g_quark_from_static_string("fit"),
      g_quark_from_static_string("contour")};
  return q;
}

void getInt(const GstStructure* s, GQuark field, gint* out) {
  const GValue* v = gst_structure_id_get_value(s, field);
  if (v && G_VALUE_HOLDS_INT(v)) *out = g_value_get_int(v);
}
void getDouble(const GstStructure* s, GQuark field, gdouble* out) {
  const GValue* v = gst_structure_id_get_value(s, field);
  if (v && G_VALUE_HOLDS_DOUBLE(v)) *out = g_value_get_double(v);
}

// Reads `n` doubles from an array field; FALSE when absent or malformed.
gboolean readDoubles(const GstStructure* s, GQuark field, gdouble* out, guint n) {
  const GValue* v = gst_structure_id_get_value(s, field);
  if (!v || !GST_VALUE_HOLDS_ARRAY(v) || gst_value_array_get_size(v) != n) return FALSE;
  for (guint i = 0; i < n; ++i) {
    const GValue* e = gst_value_array_get_value(v, i);
    if (!G_VALUE_HOLDS_DOUBLE(e)) return FALSE;
    out[i] = g_value_get_double(e);
  }
  return TRUE;
}

void setDoubles(GstStructure* s, GQuark field, const gdouble* in, guint n) {
  GValue arr = G_VALUE_INIT;
  gst_value_array_init(&arr, n);
  for (guint i = 0; i < n; ++i) {
    GValue e = G_VALUE_INIT;
    g_value_init(&e, G_TYPE_DOUBLE);
    g_value_set_double(&e, in[i]);
    gst_value_array_append_and_take_value(&arr, &e);
  }
  gst_structure_id_take_value(s, field, &arr);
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

gint dtt_buffer_next_roi_id(GstBuffer* buffer) {
  g_return_val_if_fail(buffer != nullptr, 1);
  gint64 next_id = 1;
  gpointer state = nullptr;
  while (GstMeta* m = gst_buffer_iterate_meta_filtered(buffer, &state, GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE))
    next_id = std::max<gint64>(next_id, static_cast<gint64>(reinterpret_cast<GstVideoRegionOfInterestMeta*>(m)->id) + 1);
  return static_cast<gint>(std::min<gint64>(next_id, G_MAXINT));  // another element's G_MAXINT: no overflow
}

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
  d.id = roi->id;
  // The params are few (two of ours, maybe others'): find them by name quark.
  const Quarks& q = quarks();
  GstStructure *det = nullptr, *s = nullptr;
  for (GList* l = roi->params; l; l = l->next) {
    GstStructure* p = static_cast<GstStructure*>(l->data);
    if (!det && gst_structure_get_name_id(p) == q.detection) det = p;
    else if (!s && gst_structure_get_name_id(p) == q.dtt) s = p;
  }
  if (det) {
    getDouble(det, q.confidence, &d.confidence);
    getInt(det, q.label_id, &d.object_id);
    d.score = d.confidence * 100.0;
  }
  if (s) {
    d.from_dtt = TRUE;
    getDouble(s, q.score, &d.score);
    d.confidence = d.score / 100.0;
    getInt(s, q.object_id, &d.object_id);
    getInt(s, q.template_id, &d.template_id);
    getInt(s, q.view_id, &d.view_id);
    getDouble(s, q.rotation, &d.rotation);
    getDouble(s, q.scale, &d.scale);
    getInt(s, q.origin_x, &d.origin_x);
    getInt(s, q.origin_y, &d.origin_y);
    getInt(s, q.box_x, &d.x);
    getInt(s, q.box_y, &d.y);
    getInt(s, q.box_width, &d.width);
    getInt(s, q.box_height, &d.height);
    d.has_pose = readDoubles(s, q.pose_R, d.R, 9) && readDoubles(s, q.pose_t, d.t, 3);
    d.has_rbox = readDoubles(s, q.rbox, d.rbox, 5);
    gdouble xy[2];
    d.placed = readDoubles(s, q.placement, xy, 2);
    if (d.placed) {
      d.placement_x = xy[0];
      d.placement_y = xy[1];
    }
    const GValue* r = gst_structure_id_get_value(s, q.refined);
    d.refined = r && G_VALUE_HOLDS_BOOLEAN(r) && g_value_get_boolean(r);
    getDouble(s, q.fit, &d.fit);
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
  g_return_val_if_fail(buffer != nullptr, nullptr);
  // GStreamer gives every ROI id 0; without unique ids gst_buffer_get_video_region_of_interest_meta_id()
  // only ever finds a frame's first detection.
  return dtt_buffer_add_detection_with_id(buffer, d, frame_width, frame_height, dtt_buffer_next_roi_id(buffer));
}

GstVideoRegionOfInterestMeta* dtt_buffer_add_detection_with_id(GstBuffer* buffer, const DttDetection* d,
                                                               guint frame_width, guint frame_height, gint id) {
  g_return_val_if_fail(buffer != nullptr && gst_buffer_is_writable(buffer), nullptr);
  g_return_val_if_fail(d != nullptr && d->object != nullptr, nullptr);
  const gint fw = static_cast<gint>(frame_width), fh = static_cast<gint>(frame_height);
  const gint x0 = std::clamp(d->x, 0, fw), y0 = std::clamp(d->y, 0, fh);
  const gint x1 = std::clamp(d->x + d->width, 0, fw), y1 = std::clamp(d->y + d->height, 0, fh);
  GstVideoRegionOfInterestMeta* roi = gst_buffer_add_video_region_of_interest_meta(
      buffer, d->object, static_cast<guint>(x0), static_cast<guint>(y0), static_cast<guint>(x1 - x0),
      static_cast<guint>(y1 - y0));
  roi->id = id;
  const double nx = fw > 0 ? 1.0 / fw : 0.0, ny = fh > 0 ? 1.0 / fh : 0.0;
  const Quarks& q = quarks();
  gst_video_region_of_interest_meta_add_param(
      roi, gst_structure_new_id(q.detection, q.label, G_TYPE_STRING, d->object, q.label_id, G_TYPE_INT, d->object_id,
                                q.confidence, G_TYPE_DOUBLE, std::clamp(d->score / 100.0, 0.0, 1.0), q.x_min,
                                G_TYPE_DOUBLE, x0 * nx, q.y_min, G_TYPE_DOUBLE, y0 * ny, q.x_max, G_TYPE_DOUBLE,
                                x1 * nx, q.y_max, G_TYPE_DOUBLE, y1 * ny, 0));
  GstStructure* s = gst_structure_new_id(
      q.dtt, q.score, G_TYPE_DOUBLE, d->score, q.object_id, G_TYPE_INT, d->object_id, q.template_id, G_TYPE_INT,
      d->template_id, q.view_id, G_TYPE_INT, d->view_id, q.rotation, G_TYPE_DOUBLE, d->rotation, q.scale,
      G_TYPE_DOUBLE, d->scale, q.origin_x, G_TYPE_INT, d->origin_x, q.origin_y, G_TYPE_INT, d->origin_y, q.box_x,
      G_TYPE_INT, d->x, q.box_y, G_TYPE_INT, d->y, q.box_width, G_TYPE_INT, d->width, q.box_height, G_TYPE_INT,
      d->height, 0);
  if (d->has_pose) {
    setDoubles(s, q.pose_R, d->R, 9);
    setDoubles(s, q.pose_t, d->t, 3);
  }
  if (d->has_rbox) setDoubles(s, q.rbox, d->rbox, 5);
  if (d->placed) {
    const gdouble xy[2] = {d->placement_x, d->placement_y};
    setDoubles(s, q.placement, xy, 2);
  }
  if (d->refined) {
    gst_structure_id_set(s, q.refined, G_TYPE_BOOLEAN, TRUE, q.fit, G_TYPE_DOUBLE, d->fit, NULL);
  }
  gst_video_region_of_interest_meta_add_param(roi, s);
  return roi;
}

static GstStructure* dttStructure(GstVideoRegionOfInterestMeta* roi) {
  for (GList* l = roi ? roi->params : nullptr; l; l = l->next) {
    GstStructure* p = static_cast<GstStructure*>(l->data);
    if (gst_structure_get_name_id(p) == quarks().dtt) return p;
  }
  return nullptr;
}

void dtt_detection_set_contour(GstVideoRegionOfInterestMeta* roi, const gfloat* xy, guint n) {
  g_return_if_fail(roi != nullptr && (xy != nullptr || n == 0));
  GstStructure* s = dttStructure(roi);
  if (!s) return;
  GValue arr = G_VALUE_INIT;
  gst_value_array_init(&arr, 2 * n);
  for (guint i = 0; i < 2 * n; ++i) {
    GValue e = G_VALUE_INIT;
    g_value_init(&e, G_TYPE_FLOAT);
    g_value_set_float(&e, xy[i]);
    gst_value_array_append_and_take_value(&arr, &e);
  }
  gst_structure_id_take_value(s, quarks().contour, &arr);
}

guint dtt_detection_get_contour(const DttDetection* d, gfloat* xy, guint max) {
  g_return_val_if_fail(d != nullptr, 0);
  const GstStructure* s = dttStructure(d->meta);
  const GValue* v = s ? gst_structure_id_get_value(s, quarks().contour) : nullptr;
  if (!v || !GST_VALUE_HOLDS_ARRAY(v)) return 0;
  const guint n = gst_value_array_get_size(v) / 2;
  for (guint i = 0; i < n && i < max && xy; ++i)
    for (guint k = 0; k < 2; ++k) {
      const GValue* e = gst_value_array_get_value(v, 2 * i + k);
      xy[2 * i + k] = G_VALUE_HOLDS_FLOAT(e) ? g_value_get_float(e) : 0.0f;
    }
  return n;
}

}  // extern "C"
