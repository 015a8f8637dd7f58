/**
 * SECTION:element-dttdetect
 * @title: dttdetect
 *
 * A bin of dttrank ! dttgradient ! dttmatch ! dttnms for one-element pipelines; dttrank ranks the
 * objects only when `rank` names a ranking network (it passes frames through otherwise). The gradient takes its
 * pyramid parameters from the model, so the maps always fit it. With a network and a ranked or first-match
 * search (as set when the bin starts) the gradient passes frames through: dttmatch then builds the maps of the
 * part of the frame that the ranked regions' search reads only. With rank-regions=proposals, dttrank
 * ranks the regions the model's own templates propose (dtt/proposals.hpp) and leaves the whole frame's
 * maps for dttmatch. Its settings and their defaults
 * are dtt-detect's: the same model on the same frames gives the same detections.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttdetect model=part.dtt threshold=85 ! dttjson location=- ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "video_mat.hpp"

#include "dtt/matcher.hpp"

#include <gst/base/gstbasetransform.h>
#include <gst/video/video.h>

struct GstDttDetect {
  GstBin parent;
  GstElement* gradient;
  GstElement* match;
  GstElement* nms;
  GstElement* rank;
};
struct GstDttDetectClass {
  GstBinClass parent_class;
};

G_DEFINE_TYPE(GstDttDetect, gst_dtt_detect, GST_TYPE_BIN)
#define DTT_DETECT(o) (reinterpret_cast<GstDttDetect*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttdetect, "dttdetect", GST_RANK_NONE, gst_dtt_detect_get_type())

namespace {

// Each bin property forwards to the child property of the same (or the given) name.
struct Proxy {
  const char* name;
  int child;  // 0 gradient, 1 match, 2 nms, 3 rank
  const char* child_name;
};
// Every setting of dtt-detect has its property here, with the same default (dtt/defaults.hpp).
const Proxy kProxies[] = {{"model", 1, "model"},
                          {"threshold", 1, "threshold"},
                          {"color-check", 1, "color-check"},
                          {"interval", 1, "interval"},
                          {"threads", 1, "threads"},
                          {"method", 1, "method"},
                          {"search", 1, "search"},
                          {"rank-confidence", 1, "rank-confidence"},
                          {"calibrated", 1, "calibrated"},
                          {"cascade-best", 1, "cascade-best"},
                          {"objects", 1, "objects"},
                          {"refine", 1, "refine"},
                          {"min-fit", 1, "min-fit"},
                          {"contour", 1, "contour"},
                          {"watch-model", 1, "watch-model"},
                          {"watch-interval", 1, "watch-interval"},
                          {"iou-threshold", 2, "iou-threshold"},
                          {"nms-mode", 2, "mode"},
                          {"nms-overlap", 2, "overlap"},
                          {"max-detections", 2, "max-detections"},
                          {"max-per-object", 2, "max-per-object"},
                          {"rank", 3, "network"},
                          {"top-k", 3, "top-k"},
                          {"min-score", 3, "min-score"},
                          {"rank-regions", 3, "regions"},
                          {"proposals", 3, "proposals"},
                          {"proposal-templates", 3, "proposal-templates"},
                          {"proposal-threshold", 3, "proposal-threshold"}};
constexpr guint kNumProxies = sizeof(kProxies) / sizeof(kProxies[0]);

GstElement* child(GstDttDetect* self, int which) {
  GstElement* const children[] = {self->gradient, self->match, self->nms, self->rank};
  return children[which];
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstDttDetect* self = DTT_DETECT(object);
  if (id < 1 || id > kNumProxies) {
    G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
    return;
  }
  const Proxy& p = kProxies[id - 1];
  g_object_set_property(G_OBJECT(child(self, p.child)), p.child_name, value);
  if (g_str_equal(p.name, "color-check")) {  // the gradient builds the colour map the check needs
    g_object_set(self->gradient, "color-map", static_cast<gboolean>(g_value_get_float(value) > 0), nullptr);
    // and the proposals check as dtt-detect's do
    g_object_set(self->rank, "proposal-color-check", static_cast<gdouble>(g_value_get_float(value)), nullptr);
  }
  if (g_str_equal(p.name, "model")) {
    // The gradient reads its parameters from the model when it starts.
    GstState state = GST_STATE_NULL;
    gst_element_get_state(self->gradient, &state, nullptr, 0);
    if (state <= GST_STATE_READY) g_object_set_property(G_OBJECT(self->gradient), "model", value);
  }
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  GstDttDetect* self = DTT_DETECT(object);
  if (id < 1 || id > kNumProxies) {
    G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
    return;
  }
  const Proxy& p = kProxies[id - 1];
  g_object_get_property(G_OBJECT(child(self, p.child)), p.child_name, value);
}

// The gradient reads its pyramid parameters from the model when it starts. A model that
// watch-model waits for (not written yet) has none to give: the gradient then uses the default
// parameters, which is what dttlearn writes, and dttmatch recomputes the maps if they differ.
GstStateChangeReturn changeState(GstElement* element, GstStateChange transition) {
  GstDttDetect* self = DTT_DETECT(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
    gchar* model = nullptr;
    gboolean watch = FALSE;
    g_object_get(self->match, "model", &model, "watch-model", &watch, nullptr);
    const bool waiting = watch && model && !g_file_test(model, G_FILE_TEST_EXISTS);
    g_object_set(self->gradient, "model", waiting ? nullptr : model, nullptr);
    // rank-regions=proposals: the same templates propose (a model watch-model still waits for
    // cannot: dttrank then fails the start, saying it needs a model)
    g_object_set(self->rank, "model", waiting ? nullptr : model, nullptr);
    g_free(model);
    gchar* net = nullptr;
    gint search = 0;
    g_object_get(self->rank, "network", &net, nullptr);
    g_object_get(self->match, "search", &search, nullptr);
    const bool ranking = net != nullptr && *net != '\0';
    gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self->rank), !ranking);
    // Ranked searches in regions: dttmatch builds the maps of the regions' search area only, for
    // less than the whole frame's that the gradient would build.
    gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self->gradient),
                                       ranking && search != static_cast<gint>(dtt::SearchMode::All));
    g_free(net);
  }
  return GST_ELEMENT_CLASS(gst_dtt_detect_parent_class)->change_state(element, transition);
}

}  // namespace

static void gst_dtt_detect_class_init(GstDttDetectClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  element->change_state = changeState;
  // Copy the children's property specs (type, range, default, blurb) under the bin's names.
  const GType types[4] = {gst_dtt_gradient_get_type(), gst_dtt_match_get_type(), gst_dtt_nms_get_type(),
                          gst_dtt_rank_get_type()};
  GObjectClass* classes[4] = {};
  for (int i = 0; i < 4; ++i) classes[i] = G_OBJECT_CLASS(g_type_class_ref(types[i]));
  for (guint i = 0; i < kNumProxies; ++i) {
    GParamSpec* src = g_object_class_find_property(classes[kProxies[i].child], kProxies[i].child_name);
    g_assert(src != nullptr);
    const GParamFlags flags = static_cast<GParamFlags>((src->flags & ~G_PARAM_STATIC_NAME) | G_PARAM_STATIC_STRINGS);
    GParamSpec* spec = nullptr;
    GValue def = G_VALUE_INIT;
    g_value_init(&def, src->value_type);
    g_param_value_set_default(src, &def);
    if (G_IS_PARAM_SPEC_STRING(src))
      spec = g_param_spec_string(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                                 g_value_get_string(&def), flags);
    else if (G_IS_PARAM_SPEC_FLOAT(src))
      spec = g_param_spec_float(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                                G_PARAM_SPEC_FLOAT(src)->minimum, G_PARAM_SPEC_FLOAT(src)->maximum,
                                g_value_get_float(&def), flags);
    else if (G_IS_PARAM_SPEC_INT(src))
      spec = g_param_spec_int(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                              G_PARAM_SPEC_INT(src)->minimum, G_PARAM_SPEC_INT(src)->maximum, g_value_get_int(&def),
                              flags);
    else if (G_IS_PARAM_SPEC_UINT(src))
      spec = g_param_spec_uint(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                               G_PARAM_SPEC_UINT(src)->minimum, G_PARAM_SPEC_UINT(src)->maximum,
                               g_value_get_uint(&def), flags);
    else if (G_IS_PARAM_SPEC_ENUM(src))
      spec = g_param_spec_enum(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                               src->value_type, g_value_get_enum(&def), flags);
    else if (G_IS_PARAM_SPEC_DOUBLE(src))
      spec = g_param_spec_double(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                                 G_PARAM_SPEC_DOUBLE(src)->minimum, G_PARAM_SPEC_DOUBLE(src)->maximum,
                                 g_value_get_double(&def), flags);
    else if (G_IS_PARAM_SPEC_BOOLEAN(src))
      spec = g_param_spec_boolean(kProxies[i].name, g_param_spec_get_nick(src), g_param_spec_get_blurb(src),
                                  g_value_get_boolean(&def), flags);
    g_value_unset(&def);
    g_assert(spec != nullptr);
    g_object_class_install_property(gobject, i + 1, spec);
  }
  for (GObjectClass* c : classes) g_type_class_unref(c);

  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_ANALYSIS_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  caps = gst_caps_from_string("video/x-raw(ANY)");
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT detector", "Filter/Analyzer/Video",
      "dttrank ! dttgradient ! dttmatch ! dttnms in one element. Example: gst-launch-1.0 filesrc location=clip.avi ! decodebin "
      "! videoconvert ! dttdetect model=part.dtt threshold=85 ! dttjson location=- ! fakesink",
      "gst-dtt developers");
}

static void gst_dtt_detect_init(GstDttDetect* self) {
  self->gradient = gst_element_factory_make("dttgradient", "gradient");
  self->match = gst_element_factory_make("dttmatch", "match");
  self->nms = gst_element_factory_make("dttnms", "nms");
  self->rank = gst_element_factory_make("dttrank", "rank");
  gst_bin_add_many(GST_BIN(self), self->rank, self->gradient, self->match, self->nms, nullptr);
  gst_element_link_many(self->rank, self->gradient, self->match, self->nms, nullptr);
  GstPad* sink = gst_element_get_static_pad(self->rank, "sink");
  GstPad* src = gst_element_get_static_pad(self->nms, "src");
  GstElementClass* klass = GST_ELEMENT_GET_CLASS(self);
  gst_element_add_pad(GST_ELEMENT(self), gst_ghost_pad_new_from_template(
                                             "sink", sink, gst_element_class_get_pad_template(klass, "sink")));
  gst_element_add_pad(GST_ELEMENT(self), gst_ghost_pad_new_from_template(
                                             "src", src, gst_element_class_get_pad_template(klass, "src")));
  gst_object_unref(sink);
  gst_object_unref(src);
}
