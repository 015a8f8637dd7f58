/**
 * SECTION:element-dttgradient
 * @title: dttgradient
 *
 * Computes the quantized gradient-orientation pyramid and response memories of each frame once and
 * attaches them as a refcounted meta, which every dttmatch downstream (also behind a tee)
 * reuses. With debug-view=true the picture is replaced by a false-colour view of the
 * orientations.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=part.dtt ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "model_cache.hpp"
#include "pyramid_meta.hpp"
#include "video_mat.hpp"

#include "dtt/pyramid.hpp"

#include <gst/video/gstvideofilter.h>
#include <opencv2/imgproc.hpp>

#include <atomic>

GST_DEBUG_CATEGORY_STATIC(dtt_gradient_debug);
#define GST_CAT_DEFAULT dtt_gradient_debug

struct DttGradientImpl {
  dtt::Params params;      // under the object lock
  std::string model_path;  // when set, the params come from this model at start
  bool debug_view = false;
  bool color_map = false;
  std::atomic<guint64> computed{0};
  std::unique_ptr<dtt::PyramidBuilder> builder;  // streaming thread only; reuses frame buffers
};

struct GstDttGradient {
  GstVideoFilter parent;
  DttGradientImpl* impl;
};
struct GstDttGradientClass {
  GstVideoFilterClass parent_class;
};

G_DEFINE_TYPE(GstDttGradient, gst_dtt_gradient, GST_TYPE_VIDEO_FILTER)
#define DTT_GRADIENT(o) (reinterpret_cast<GstDttGradient*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttgradient, "dttgradient", GST_RANK_NONE, gst_dtt_gradient_get_type())

enum { PROP_0, PROP_WEAK_THRESHOLD, PROP_VOTE_MIN, PROP_BLUR, PROP_SPREADING, PROP_MODEL, PROP_DEBUG_VIEW, PROP_COLOR_MAP, PROP_COMPUTED };

namespace {

// One colour per orientation label (0..7); black where no orientation.
cv::Mat falseColour(const cv::Mat& quantized) {
  static const cv::Vec3b palette[8] = {{0, 0, 255},   {0, 128, 255}, {0, 255, 255}, {0, 255, 0},
                                       {255, 255, 0}, {255, 0, 0},   {255, 0, 255}, {128, 128, 255}};
  cv::Mat out(quantized.size(), CV_8UC3, cv::Scalar::all(0));
  for (int y = 0; y < quantized.rows; ++y) {
    const uint8_t* q = quantized.ptr<uint8_t>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < quantized.cols; ++x)
      if (q[x]) o[x] = palette[__builtin_ctz(q[x]) & 7];
  }
  return out;
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  DttGradientImpl* impl = DTT_GRADIENT(object)->impl;
  GST_OBJECT_LOCK(object);
  dtt::Params p = impl->params;
  switch (id) {
    case PROP_WEAK_THRESHOLD: p.weak_threshold = g_value_get_float(value); break;
    case PROP_VOTE_MIN: p.vote_min = g_value_get_int(value); break;
    case PROP_BLUR: p.blur_ksize = g_value_get_int(value); break;
    case PROP_SPREADING: {
      const char* s = g_value_get_string(value);
      if (!s || !dtt::Params::parseSpreading(s, p.T)) {
        GST_OBJECT_UNLOCK(object);
        GST_WARNING_OBJECT(object, "spreading \"%s\" is not a comma list of integers; kept \"%s\"", s ? s : "",
                           impl->params.spreadingText().c_str());
        return;
      }
      break;
    }
    case PROP_MODEL: {
      const char* s = g_value_get_string(value);
      impl->model_path = s ? s : "";
      break;
    }
    case PROP_DEBUG_VIEW: impl->debug_view = g_value_get_boolean(value); break;
    case PROP_COLOR_MAP: impl->color_map = g_value_get_boolean(value); break;
    default:
      GST_OBJECT_UNLOCK(object);
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      return;
  }
  const std::string err = p.validate();
  if (err.empty()) impl->params = p;
  GST_OBJECT_UNLOCK(object);
  if (!err.empty()) GST_WARNING_OBJECT(object, "rejected %s: %s", pspec->name, err.c_str());
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttGradientImpl* impl = DTT_GRADIENT(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_WEAK_THRESHOLD: g_value_set_float(value, impl->params.weak_threshold); break;
    case PROP_VOTE_MIN: g_value_set_int(value, impl->params.vote_min); break;
    case PROP_BLUR: g_value_set_int(value, impl->params.blur_ksize); break;
    case PROP_SPREADING: g_value_set_string(value, impl->params.spreadingText().c_str()); break;
    case PROP_MODEL: g_value_set_string(value, impl->model_path.empty() ? nullptr : impl->model_path.c_str()); break;
    case PROP_DEBUG_VIEW: g_value_set_boolean(value, impl->debug_view); break;
    case PROP_COLOR_MAP: g_value_set_boolean(value, impl->color_map); break;
    case PROP_COMPUTED: g_value_set_uint64(value, impl->computed.load()); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

gboolean start(GstBaseTransform* trans) {
  GstElement* el = GST_ELEMENT(trans);
  DttGradientImpl* impl = DTT_GRADIENT(trans)->impl;
  impl->computed = 0;
  GST_OBJECT_LOCK(trans);
  const std::string path = impl->model_path;
  GST_OBJECT_UNLOCK(trans);
  if (path.empty()) return TRUE;
  try {
    auto model = dttLoadModelShared(path);
    GST_OBJECT_LOCK(trans);
    impl->params = model->params;
    GST_OBJECT_UNLOCK(trans);
    GST_INFO_OBJECT(trans, "pyramid parameters from %s: spreading %s", path.c_str(),
                    model->params.spreadingText().c_str());
    return TRUE;
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(el, RESOURCE, OPEN_READ, ("Could not load model \"%s\".", path.c_str()), ("%s", e.what()));
    return FALSE;
  }
}

GstFlowReturn transformIp(GstBaseTransform* trans, GstBuffer* buf) {
  GstVideoFilter* filter = GST_VIDEO_FILTER(trans);
  DttGradientImpl* impl = DTT_GRADIENT(trans)->impl;
  return dttGuard(GST_ELEMENT(trans), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(trans);
    const dtt::Params params = impl->params;
    const bool debug_view = impl->debug_view, color = impl->color_map;
    GST_OBJECT_UNLOCK(trans);
    bool built = false;  // an upstream dttgradient may have done it
    auto pyramid = dttPyramidFor(buf, &filter->in_info, params, color, impl->builder, &built);
    if (!pyramid) {
      GST_ELEMENT_ERROR(trans, STREAM, FAILED, ("Could not map the frame for reading."), (nullptr));
      return GST_FLOW_ERROR;
    }
    if (built) {
      ++impl->computed;
      dttPyramidMeta().attach(buf, pyramid);
    }
    if (debug_view) {
      DttMappedFrame frame(&filter->in_info, buf, GST_MAP_READWRITE);
      if (!frame.ok()) return GST_FLOW_ERROR;
      DttCanvas(frame.frame()).blit(falseColour(pyramid->levels[0].quantized));
    }
    return GST_FLOW_OK;
  });
}

gboolean setInfo(GstVideoFilter* filter, GstCaps*, GstVideoInfo* in, GstCaps*, GstVideoInfo*) {
  GST_DEBUG_OBJECT(filter, "frames of %dx%d %s", GST_VIDEO_INFO_WIDTH(in), GST_VIDEO_INFO_HEIGHT(in),
                   GST_VIDEO_INFO_NAME(in));
  return TRUE;
}

void finalize(GObject* object) {
  delete DTT_GRADIENT(object)->impl;
  G_OBJECT_CLASS(gst_dtt_gradient_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_gradient_class_init(GstDttGradientClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_gradient_debug, "dttgradient", 0, "dtt orientation pyramid");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  const dtt::Params d;
  g_object_class_install_property(gobject, PROP_WEAK_THRESHOLD,
      g_param_spec_float("weak-threshold", "Weak threshold",
                         "Gradient magnitude below which a pixel gets no orientation (must match the model)", 0.0f,
                         10000.0f, d.weak_threshold, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_VOTE_MIN,
      g_param_spec_int("vote-min", "Vote minimum",
                       "How many of the 3x3 neighbours must share an orientation (must match the model)", 1, 9,
                       d.vote_min, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_BLUR,
      g_param_spec_int("blur", "Blur", "Gaussian kernel size before the gradients, 0 or 1 = none (must match the model)",
                       0, 31, d.blur_ksize, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_SPREADING,
      g_param_spec_string("spreading", "Spreading",
                          "Spreading size T per pyramid level, comma separated, level 0 first (must match the model)",
                          d.spreadingText().c_str(), DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MODEL,
      g_param_spec_string("model", "Model", "Optional model file whose pyramid parameters override the ones above",
                          nullptr, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_DEBUG_VIEW,
      g_param_spec_boolean("debug-view", "Debug view",
                           "Replace the picture with a false-colour view of the quantized orientations", FALSE,
                           DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_COLOR_MAP,
      g_param_spec_boolean("color-map", "Colour map",
                           "Also compute the colour classes of each frame, for dttmatch color-check (frames with "
                           "colour only: every format but GRAY8)",
                           FALSE, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_COMPUTED,
      g_param_spec_uint64("pyramids-computed", "Pyramids computed", "Frames whose pyramid this element computed", 0,
                          G_MAXUINT64, 0, DTT_PARAM_STATS));

  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_ANALYSIS_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT gradient pyramid", "Filter/Analyzer/Video",
      "Computes the quantized gradient orientations and response memories of each frame once and attaches them as "
      "meta for dttmatch. Example: gst-launch-1.0 videotestsrc ! videoconvert ! dttgradient ! dttmatch "
      "model=part.dtt ! fakesink",
      "gst-dtt developers");
  trans->start = start;
  trans->transform_ip = transformIp;
  trans->transform_ip_on_passthrough = FALSE;  // passthrough (dttdetect's choice): no maps
  GST_VIDEO_FILTER_CLASS(klass)->set_info = setInfo;
}

static void gst_dtt_gradient_init(GstDttGradient* self) {
  self->impl = new DttGradientImpl();
}
