#include "dtt/gst/ranking_meta.h"

namespace {

const gchar* const kTags[] = {GST_META_TAG_VIDEO_STR, GST_META_TAG_VIDEO_SIZE_STR,
                              GST_META_TAG_VIDEO_ORIENTATION_STR, nullptr};

// Copies the ranking to the new buffer on whole-buffer copies; drops it on anything else (a
// scale or crop would leave its region wrong).
gboolean transformRanking(GstBuffer* dest, GstCustomMeta* meta, GstBuffer*, GQuark type, gpointer data, gpointer) {
  if (!GST_META_TRANSFORM_IS_COPY(type) || static_cast<GstMetaTransformCopy*>(data)->region) return TRUE;
  GstCustomMeta* copy = gst_buffer_add_custom_meta(dest, DTT_RANKING_META);
  if (!copy) return FALSE;
  GstStructure* to = gst_custom_meta_get_structure(copy);
  const GstStructure* from = gst_custom_meta_get_structure(meta);
  for (int i = 0; i < gst_structure_n_fields(from); ++i) {
    const gchar* name = gst_structure_nth_field_name(from, static_cast<guint>(i));
    gst_structure_set_value(to, name, gst_structure_get_value(from, name));
  }
  return TRUE;
}

// The i-th ranking meta, or null.
GstCustomMeta* nthRanking(GstBuffer* buffer, guint index) {
  dtt_ranking_meta_register();
  const GstMetaInfo* info = gst_meta_get_info(DTT_RANKING_META);
  gpointer state = nullptr;
  guint i = 0;
  while (GstMeta* m = gst_buffer_iterate_meta(buffer, &state))
    if (m->info == info && i++ == index) return reinterpret_cast<GstCustomMeta*>(m);
  return nullptr;
}

}  // namespace

extern "C" {

void dtt_ranking_meta_register(void) {
  static gsize done = 0;
  if (g_once_init_enter(&done)) {
    // This library is linked into the plugin and into apps alike, each copy with its own flag:
    // the first copy registers, the others find it.
    if (!gst_meta_get_info(DTT_RANKING_META))
      gst_meta_register_custom(DTT_RANKING_META, const_cast<const gchar**>(kTags), transformRanking, nullptr, nullptr);
    g_once_init_leave(&done, 1);
  }
}

gboolean dtt_buffer_add_ranking(GstBuffer* buffer, const GstVideoRectangle* region, const gchar* const* objects,
                                const gdouble* scores, guint n) {
  if (!buffer || !gst_buffer_is_writable(buffer) || (n > 0 && (!objects || !scores))) return FALSE;
  for (guint i = 0; i < n; ++i)
    if (!objects[i]) return FALSE;
  dtt_ranking_meta_register();
  GstCustomMeta* meta = gst_buffer_add_custom_meta(buffer, DTT_RANKING_META);
  if (!meta) return FALSE;
  GstStructure* s = gst_custom_meta_get_structure(meta);
  gst_structure_set_name(s, DTT_RANKING_STRUCTURE);
  const GstVideoRectangle whole = {0, 0, 0, 0};
  const GstVideoRectangle& r = region ? *region : whole;
  gst_structure_set(s, "x", G_TYPE_INT, r.x, "y", G_TYPE_INT, r.y, "width", G_TYPE_INT, r.w, "height", G_TYPE_INT,
                    r.h, nullptr);
  GValue names = G_VALUE_INIT, values = G_VALUE_INIT;
  gst_value_array_init(&names, n);
  gst_value_array_init(&values, n);
  for (guint i = 0; i < n; ++i) {
    GValue v = G_VALUE_INIT;
    g_value_init(&v, G_TYPE_STRING);
    g_value_set_string(&v, objects[i]);
    gst_value_array_append_and_take_value(&names, &v);
    GValue d = G_VALUE_INIT;
    g_value_init(&d, G_TYPE_DOUBLE);
    g_value_set_double(&d, scores[i]);
    gst_value_array_append_and_take_value(&values, &d);
  }
  gst_structure_take_value(s, "objects", &names);
  gst_structure_take_value(s, "scores", &values);
  return TRUE;
}

guint dtt_buffer_get_ranking_count(GstBuffer* buffer) {
  guint n = 0;
  while (buffer && nthRanking(buffer, n)) ++n;
  return n;
}

guint dtt_buffer_get_ranking(GstBuffer* buffer, guint index, GstVideoRectangle* region, gboolean* whole_frame,
                             const gchar** objects, gdouble* scores, guint max) {
  GstCustomMeta* meta = buffer ? nthRanking(buffer, index) : nullptr;
  if (!meta) return 0;
  const GstStructure* s = gst_custom_meta_get_structure(meta);
  GstVideoRectangle r = {0, 0, 0, 0};
  gst_structure_get_int(s, "x", &r.x);
  gst_structure_get_int(s, "y", &r.y);
  gst_structure_get_int(s, "width", &r.w);
  gst_structure_get_int(s, "height", &r.h);
  if (region) *region = r;
  if (whole_frame) *whole_frame = r.w <= 0 || r.h <= 0;
  const GValue* names = gst_structure_get_value(s, "objects");
  const GValue* values = gst_structure_get_value(s, "scores");
  if (!names || !GST_VALUE_HOLDS_ARRAY(names)) return 0;
  const guint n = gst_value_array_get_size(names);
  const bool have_scores = values && GST_VALUE_HOLDS_ARRAY(values) && gst_value_array_get_size(values) == n;
  for (guint i = 0; i < n && i < max; ++i) {
    const GValue* name = gst_value_array_get_value(names, i);
    if (objects) objects[i] = G_VALUE_HOLDS_STRING(name) ? g_value_get_string(name) : "";
    if (scores) {
      const GValue* v = have_scores ? gst_value_array_get_value(values, i) : nullptr;
      scores[i] = v && G_VALUE_HOLDS_DOUBLE(v) ? g_value_get_double(v) : 0.0;
    }
  }
  return n;
}

}  // extern "C"
