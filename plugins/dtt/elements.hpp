// Element registration and the helpers every dtt element shares.
#pragma once

#include <gst/gst.h>

#include <exception>
#include <string>
#include <unordered_set>
#include <vector>

G_BEGIN_DECLS
GST_ELEMENT_REGISTER_DECLARE(dttgradient);
GST_ELEMENT_REGISTER_DECLARE(dttmatch);
GST_ELEMENT_REGISTER_DECLARE(dttnms);
GST_ELEMENT_REGISTER_DECLARE(dttoverlay);
GST_ELEMENT_REGISTER_DECLARE(dttjson);
GST_ELEMENT_REGISTER_DECLARE(dttdetect);
GST_ELEMENT_REGISTER_DECLARE(dttlearn);
GST_ELEMENT_REGISTER_DECLARE(dttrank);
GST_ELEMENT_REGISTER_DECLARE(dttverify);
GST_ELEMENT_REGISTER_DECLARE(dttpublish);
G_END_DECLS

// Element types, for dttdetect's property proxies.
GType gst_dtt_gradient_get_type();
GType gst_dtt_match_get_type();
GType gst_dtt_nms_get_type();
GType gst_dtt_rank_get_type();

// Flags of every property that may change while PLAYING.
#define DTT_PARAM_PLAYING \
  static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING)
#define DTT_PARAM_READY \
  static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY)
#define DTT_PARAM_STATS static_cast<GParamFlags>(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)

// Runs `body` and turns any C++ exception into an element error, so that none crosses a vfunc.
// Returns `fail` after posting the error.
template <class R, class F>
R dttGuard(GstElement* element, R fail, F&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(element, LIBRARY, FAILED, ("%s", e.what()), ("C++ exception in %s", GST_ELEMENT_NAME(element)));
  } catch (...) {
    GST_ELEMENT_ERROR(element, LIBRARY, FAILED, ("unknown C++ exception"), (nullptr));
  }
  return fail;
}

// Removes the metas in `drop` from `buffer` (dttnms' suppressed detections, dttverify's dropped ones).
inline void dttRemoveMetas(GstBuffer* buffer, std::unordered_set<GstMeta*>& drop) {
  if (drop.empty()) return;
  gst_buffer_foreach_meta(
      buffer,
      [](GstBuffer*, GstMeta** meta, gpointer ud) -> gboolean {
        if (static_cast<std::unordered_set<GstMeta*>*>(ud)->count(*meta)) *meta = nullptr;  // removes it
        return TRUE;
      },
      &drop);
}

// Same for vfuncs that cannot report an error (property access): log and go on.
template <class F>
void dttGuardVoid(GObject* object, F&& body) {
  try {
    body();
  } catch (const std::exception& e) {
    GST_WARNING_OBJECT(object, "%s", e.what());
  } catch (...) {
    GST_WARNING_OBJECT(object, "unknown C++ exception");
  }
}
