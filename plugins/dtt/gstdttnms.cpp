/**
 * SECTION:element-dttnms
 * @title: dttnms
 *
 * Non-maximum suppression of the detections dttmatch attached: removes the
 * GstVideoRegionOfInterestMeta of every suppressed detection. ROIs from other elements are
 * left alone. `overlap=rbox` or `mask` measures overlap by the parts' rotated boxes or outlines,
 * which fits elongated parts lying side by side or crossing.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=part.dtt ! dttnms iou-threshold=0.4 mode=across-objects ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "raw_matches_meta.hpp"

#include "dtt/gst/detections.hpp"
#include "dtt/nms.hpp"

#include <gst/base/gstbasetransform.h>
#include <gst/video/video.h>

#include <new>
#include <unordered_set>

GST_DEBUG_CATEGORY_STATIC(dtt_nms_debug);
#define GST_CAT_DEFAULT dtt_nms_debug

struct GstDttNms {
  GstBaseTransform parent;
  dtt::NmsOptions options;  // under the object lock
};
struct GstDttNmsClass {
  GstBaseTransformClass parent_class;
};

G_DEFINE_TYPE(GstDttNms, gst_dtt_nms, GST_TYPE_BASE_TRANSFORM)
#define DTT_NMS(o) (reinterpret_cast<GstDttNms*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttnms, "dttnms", GST_RANK_NONE, gst_dtt_nms_get_type())

enum { PROP_0, PROP_IOU, PROP_MODE, PROP_MAX_DETECTIONS, PROP_OVERLAP, PROP_MAX_PER_OBJECT };

namespace {

// The enum values are dtt::NmsMode's, the nicks the names dtt::parseNmsMode understands.
GType nmsModeType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(dtt::NmsMode::PerObject), "A detection suppresses overlapping ones of the same object",
       "per-object"},
      {static_cast<gint>(dtt::NmsMode::AcrossObjects), "The best detection suppresses overlapping ones of any object",
       "across-objects"},
      {static_cast<gint>(dtt::NmsMode::LargestWins),
       "The largest box wins; overlap is intersection over the smaller box (DTT paper)", "largest-wins"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttNmsMode", values));
  return type;
}

// The enum values are dtt::NmsOverlap's.
GType nmsOverlapType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(dtt::NmsOverlap::Box), "Axis-aligned boxes", "box"},
      {static_cast<gint>(dtt::NmsOverlap::RotatedBox), "Rotated boxes of parts learnt from images", "rbox"},
      {static_cast<gint>(dtt::NmsOverlap::Mask),
       "The parts' outlines at their poses (from a dttmatch linked right before; rotated boxes otherwise)", "mask"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttNmsOverlap", values));
  return type;
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstDttNms* self = DTT_NMS(object);
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_IOU: self->options.iou = g_value_get_float(value); break;
    case PROP_MODE: self->options.mode = static_cast<dtt::NmsMode>(g_value_get_enum(value)); break;
    case PROP_MAX_DETECTIONS: self->options.max_detections = g_value_get_int(value); break;
    case PROP_MAX_PER_OBJECT: self->options.max_per_object = g_value_get_int(value); break;
    case PROP_OVERLAP: self->options.overlap = static_cast<dtt::NmsOverlap>(g_value_get_enum(value)); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  GstDttNms* self = DTT_NMS(object);
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_IOU: g_value_set_float(value, self->options.iou); break;
    case PROP_MODE: g_value_set_enum(value, static_cast<gint>(self->options.mode)); break;
    case PROP_MAX_DETECTIONS: g_value_set_int(value, self->options.max_detections); break;
    case PROP_MAX_PER_OBJECT: g_value_set_int(value, self->options.max_per_object); break;
    case PROP_OVERLAP: g_value_set_enum(value, static_cast<gint>(self->options.overlap)); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

GstFlowReturn transformIp(GstBaseTransform* trans, GstBuffer* buf) {
  GstDttNms* self = DTT_NMS(trans);
  return dttGuard(GST_ELEMENT(trans), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(trans);
    const dtt::NmsOptions options = self->options;
    GST_OBJECT_UNLOCK(trans);
    const auto& raw_meta = dttRawMatchesMeta();
    if (const auto raw = raw_meta.find(buf, [](const DttRawMatches&) { return true; })) {  // from a dttmatch right before
      raw_meta.remove(buf);
      const std::vector<size_t> keep = dtt::nmsKeep(raw->matches, options, raw->model.get());
      dtt::gst::attachMatches(buf, *raw->model, raw->matches, raw->width, raw->height, &keep, raw->contour);
      GST_LOG_OBJECT(trans, "kept %zu of %zu raw matches", keep.size(), raw->matches.size());
      return GST_FLOW_OK;
    }
    const std::vector<DttDetection> dets = dtt::gst::dttDetections(buf);
    if (dets.empty()) return GST_FLOW_OK;
    std::vector<dtt::Match> matches;
    matches.reserve(dets.size());
    for (const DttDetection& d : dets) matches.push_back(dtt::gst::toMatch(d));
    // Remove the ROI metas of the detections NMS does not keep.
    std::unordered_set<GstMeta*> drop;
    for (const DttDetection& d : dets) drop.insert(reinterpret_cast<GstMeta*>(d.meta));
    for (size_t i : dtt::nmsKeep(matches, options)) drop.erase(reinterpret_cast<GstMeta*>(dets[i].meta));
    const size_t dropped = drop.size();
    dttRemoveMetas(buf, drop);
    GST_LOG_OBJECT(trans, "kept %zu of %zu detections", dets.size() - dropped, dets.size());
    return GST_FLOW_OK;
  });
}

}  // namespace

static void gst_dtt_nms_class_init(GstDttNmsClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_nms_debug, "dttnms", 0, "dtt non-maximum suppression");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  const dtt::NmsOptions d;
  g_object_class_install_property(gobject, PROP_IOU,
      g_param_spec_float("iou-threshold", "IoU threshold",
                         "Overlap above which the weaker (or, for largest-wins, smaller) detection is removed (1 = "
                         "no suppression)",
                         0.0f, 1.0f, d.iou, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MODE,
      g_param_spec_enum("mode", "Mode", "Which detections suppress which", nmsModeType(), static_cast<gint>(d.mode),
                        DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MAX_DETECTIONS,
      g_param_spec_int("max-detections", "Max detections", "Keep the best N detections after NMS (0 = all)", 0,
                       G_MAXINT, d.max_detections, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MAX_PER_OBJECT,
      g_param_spec_int("max-per-object", "Max per object",
                       "Keep the best N detections of each object after NMS (0 = all); bounds dttverify's crops",
                       0, G_MAXINT, d.max_per_object, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_OVERLAP,
      g_param_spec_enum("overlap", "Overlap",
                        "How overlap is measured: box, rbox (rotated boxes: elongated parts at any angle) or mask "
                        "(the parts' outlines)",
                        nmsOverlapType(), static_cast<gint>(d.overlap), DTT_PARAM_PLAYING));
  GstCaps* caps = gst_caps_from_string("video/x-raw(ANY)");
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT non-maximum suppression", "Filter/Analyzer/Video",
      "Removes the region-of-interest metas of overlapping, weaker dtt detections. Example: gst-launch-1.0 ... ! "
      "dttmatch model=part.dtt ! dttnms iou-threshold=0.4 mode=across-objects ! fakesink",
      "gst-dtt developers");
  trans->transform_ip = transformIp;
  gst_type_mark_as_plugin_api(nmsModeType(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(nmsOverlapType(), static_cast<GstPluginAPIFlags>(0));
}

static void gst_dtt_nms_init(GstDttNms* self) {
  new (&self->options) dtt::NmsOptions();
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
}
