/**
 * SECTION:element-dttoverlay
 * @title: dttoverlay
 *
 * Draws the detections on the picture as `draw` says (combinable flags): box, rbox (the rotated
 * box), contour (the part's outline at its found pose, as shape matchers show it), label (name
 * and score), features (the matched template's) and pose (6D axes). Contours and features need
 * the model, unless dttmatch attached the contours (contour=true). Works on BGR, BGRx, RGB, RGBx,
 * I420 and NV12 frames and respects their strides.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=part.dtt ! dttnms overlap=rbox ! dttoverlay model=part.dtt draw=contour+rbox+label ! videoconvert ! autovideosink
 * ]|
 */
#include "elements.hpp"
#include "learn_meta.hpp"
#include "dtt/gst/ranking_meta.h"
#include "model_cache.hpp"
#include "video_mat.hpp"

#include "dtt/draw.hpp"
#include "dtt/gst/detections.hpp"

#include <gst/video/gstvideofilter.h>
#include <opencv2/imgproc.hpp>

#include <cstdio>

GST_DEBUG_CATEGORY_STATIC(dtt_overlay_debug);
#define GST_CAT_DEFAULT dtt_overlay_debug

struct DttOverlayImpl {
  std::string model_path;  // under the object lock, like the flags
  unsigned draw = dtt::kDrawDefault;  // dtt::DrawFlags
  int thickness = 2;
  std::shared_ptr<const dtt::Model> model;
};

struct GstDttOverlay {
  GstVideoFilter parent;
  DttOverlayImpl* impl;
};
struct GstDttOverlayClass {
  GstVideoFilterClass parent_class;
};

G_DEFINE_TYPE(GstDttOverlay, gst_dtt_overlay, GST_TYPE_VIDEO_FILTER)
#define DTT_OVERLAY(o) (reinterpret_cast<GstDttOverlay*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttoverlay, "dttoverlay", GST_RANK_NONE, gst_dtt_overlay_get_type())

enum { PROP_0, PROP_MODEL, PROP_LABELS, PROP_FEATURES, PROP_POSE, PROP_THICKNESS, PROP_DRAW };

namespace {

// The flag values are dtt::DrawFlags'.
GType drawFlagsType() {
  static GType type = 0;
  static const GFlagsValue values[] = {
      {dtt::kDrawBox, "The axis-aligned box", "box"},
      {dtt::kDrawRotatedBox, "The rotated box (parts learnt from images)", "rbox"},
      {dtt::kDrawContour, "The part's outline at its pose (needs model), else the template's features", "contour"},
      {dtt::kDrawLabel, "Object name and score", "label"},
      {dtt::kDrawFeatures, "The matched template's features (needs model)", "features"},
      {dtt::kDrawPose, "6D pose axes (needs model and a posed detection)", "pose"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_flags_register_static("GstDttDrawFlags", values));
  return type;
}

void drawDetection(DttCanvas& canvas, const DttDetection& d, const dtt::Model* model, const DttOverlayImpl& opt) {
  const dtt::Match m = dtt::gst::toMatch(d);
  dtt::Pose pose;
  pose.valid = d.has_pose;
  for (int i = 0; i < 9; ++i) pose.R.val[i] = d.R[i];
  for (int i = 0; i < 3; ++i) pose.t[i] = d.t[i];
  // A contour the ROI carries (dttmatch contour=true) needs no model.
  std::vector<dtt::DrawPrimitive> prims;
  unsigned flags = opt.draw;
  const guint n = (flags & dtt::kDrawContour) ? dtt_detection_get_contour(&d, nullptr, 0) : 0;
  if (n > 0) {
    std::vector<float> xy(2 * n);
    dtt_detection_get_contour(&d, xy.data(), n);
    dtt::DrawPrimitive p;
    p.colour = dtt::objectColour(d.object_id);
    for (guint i = 0; i < n; ++i) p.points.emplace_back(xy[2 * i], xy[2 * i + 1]);
    p.closed = d.placed;
    p.kind = d.placed ? dtt::DrawPrimitive::Polyline : dtt::DrawPrimitive::Dot;
    p.size = d.placed ? static_cast<float>(opt.thickness) : 1.5f;
    prims.push_back(p);
    flags &= ~static_cast<unsigned>(dtt::kDrawContour);
  }
  const bool model_fits = model && d.template_id >= 0 && d.template_id < static_cast<int>(model->templates.size());
  const std::vector<dtt::DrawPrimitive> more = dtt::detectionPrimitives(
      model_fits ? model : nullptr, m, d.object ? d.object : "?", &pose, model_fits ? &model->camera : nullptr, flags,
      opt.thickness);
  prims.insert(prims.end(), more.begin(), more.end());
  for (const dtt::DrawPrimitive& p : prims)
    canvas.draw(p.colour, [&](cv::Mat& plane, double s, const cv::Scalar& c) { dtt::renderPrimitive(plane, p, s, &c); });
}

// What a dttlearn upstream did with the frame: its region (green when it gave a new template,
// yellow otherwise) and the object's live template count at the top left.
void drawLearnStatus(DttCanvas& canvas, const DttLearnStatus& st, int thickness) {
  const cv::Scalar yellow(0, 220, 255), green(60, 220, 60), grey(200, 200, 200);
  std::vector<dtt::DrawPrimitive> prims;
  if (st.has_region) {
    dtt::DrawPrimitive box;
    box.colour = st.kept ? green : yellow;
    const cv::Rect& r = st.region;
    box.points = {cv::Point2f(r.x, r.y), cv::Point2f(r.x + r.width, r.y), cv::Point2f(r.x + r.width, r.y + r.height),
                  cv::Point2f(r.x, r.y + r.height)};
    box.size = static_cast<float>(thickness);
    prims.push_back(box);
  }
  dtt::DrawPrimitive text;
  text.kind = dtt::DrawPrimitive::Text;
  text.colour = st.learning ? (st.kept ? green : yellow) : grey;
  char b[200];
  std::snprintf(b, sizeof b, "%s %s: %d templates", st.learning ? "learning" : "paused", st.object.c_str(),
                st.templates);
  text.text = b;
  text.points = {cv::Point2f(8, 20)};
  text.size = 1.2f;
  prims.push_back(text);
  for (const dtt::DrawPrimitive& p : prims)
    canvas.draw(p.colour, [&](cv::Mat& plane, double s, const cv::Scalar& c) { dtt::renderPrimitive(plane, p, s, &c); });
}

// The rankings of a dttrank upstream: each region's box with its three best objects above it,
// the whole frame's at the top left (below dttlearn's status line when there is one).
void drawRankings(DttCanvas& canvas, GstBuffer* buf, int thickness, bool learning) {
  const guint count = dtt_buffer_get_ranking_count(buf);
  const cv::Scalar cyan(230, 200, 40);
  std::vector<dtt::DrawPrimitive> prims;
  for (guint i = 0; i < count; ++i) {
    const gchar* names[3] = {nullptr, nullptr, nullptr};
    gdouble scores[3] = {0, 0, 0};
    GstVideoRectangle r{0, 0, 0, 0};
    gboolean whole = FALSE;
    const guint n = std::min(3u, dtt_buffer_get_ranking(buf, i, &r, &whole, names, scores, 3));
    std::string label;
    for (guint k = 0; k < n; ++k) {
      char b[96];
      std::snprintf(b, sizeof b, "%s%s %.2f", k ? ", " : "", names[k], scores[k]);
      label += b;
    }
    if (label.empty()) label = "(none)";
    dtt::DrawPrimitive text;
    text.kind = dtt::DrawPrimitive::Text;
    text.colour = cyan;
    text.size = 1.0f;
    if (whole) {
      text.text = "ranked: " + label;
      text.points = {cv::Point2f(8, learning ? 44.0f : 20.0f)};
    } else {
      dtt::DrawPrimitive box;
      box.colour = cyan;
      box.points = {cv::Point2f(r.x, r.y), cv::Point2f(r.x + r.w, r.y), cv::Point2f(r.x + r.w, r.y + r.h),
                    cv::Point2f(r.x, r.y + r.h)};
      box.size = static_cast<float>(std::max(1, thickness / 2));
      prims.push_back(box);
      text.text = label;
      text.points = {cv::Point2f(r.x, std::max(12, r.y - 6))};
    }
    prims.push_back(text);
  }
  for (const dtt::DrawPrimitive& p : prims)
    canvas.draw(p.colour, [&](cv::Mat& plane, double s, const cv::Scalar& c) { dtt::renderPrimitive(plane, p, s, &c); });
}

void setFlag(unsigned& flags, unsigned bit, bool on) { flags = on ? (flags | bit) : (flags & ~bit); }

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  DttOverlayImpl* impl = DTT_OVERLAY(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_MODEL: {
      const char* s = g_value_get_string(value);
      impl->model_path = s ? s : "";
      break;
    }
    // The booleans of earlier releases set one flag each.
    case PROP_LABELS: setFlag(impl->draw, dtt::kDrawLabel, g_value_get_boolean(value)); break;
    case PROP_FEATURES: setFlag(impl->draw, dtt::kDrawFeatures, g_value_get_boolean(value)); break;
    case PROP_POSE: setFlag(impl->draw, dtt::kDrawPose, g_value_get_boolean(value)); break;
    case PROP_DRAW: impl->draw = g_value_get_flags(value); break;
    case PROP_THICKNESS: impl->thickness = g_value_get_int(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttOverlayImpl* impl = DTT_OVERLAY(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_MODEL: g_value_set_string(value, impl->model_path.empty() ? nullptr : impl->model_path.c_str()); break;
    case PROP_LABELS: g_value_set_boolean(value, (impl->draw & dtt::kDrawLabel) != 0); break;
    case PROP_FEATURES: g_value_set_boolean(value, (impl->draw & dtt::kDrawFeatures) != 0); break;
    case PROP_POSE: g_value_set_boolean(value, (impl->draw & dtt::kDrawPose) != 0); break;
    case PROP_DRAW: g_value_set_flags(value, impl->draw); break;
    case PROP_THICKNESS: g_value_set_int(value, impl->thickness); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

gboolean start(GstBaseTransform* trans) {
  DttOverlayImpl* impl = DTT_OVERLAY(trans)->impl;
  GST_OBJECT_LOCK(trans);
  const std::string path = impl->model_path;
  GST_OBJECT_UNLOCK(trans);
  std::shared_ptr<const dtt::Model> model;
  if (!path.empty()) {
    try {
      model = dttLoadModelShared(path);
    } catch (const std::exception& e) {
      GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_READ, ("Could not load model \"%s\".", path.c_str()), ("%s", e.what()));
      return FALSE;
    }
  }
  GST_OBJECT_LOCK(trans);
  impl->model = model;
  GST_OBJECT_UNLOCK(trans);
  return TRUE;
}

GstFlowReturn transformFrameIp(GstVideoFilter* filter, GstVideoFrame* frame) {
  DttOverlayImpl* impl = DTT_OVERLAY(filter)->impl;
  return dttGuard(GST_ELEMENT(filter), GST_FLOW_ERROR, [&]() {
    const std::vector<DttDetection> dets = dtt::gst::detections(frame->buffer);
    const auto learning = dttLearnMeta().find(frame->buffer, [](const DttLearnStatus&) { return true; });
    if (dets.empty() && !learning && dtt_buffer_get_ranking_count(frame->buffer) == 0) return GST_FLOW_OK;
    GST_OBJECT_LOCK(filter);
    const DttOverlayImpl opt = *impl;
    GST_OBJECT_UNLOCK(filter);
    DttCanvas canvas(*frame);
    for (const DttDetection& d : dets) drawDetection(canvas, d, opt.model.get(), opt);
    if (learning) drawLearnStatus(canvas, *learning, opt.thickness);
    drawRankings(canvas, frame->buffer, opt.thickness, static_cast<bool>(learning));
    return GST_FLOW_OK;
  });
}

void finalize(GObject* object) {
  delete DTT_OVERLAY(object)->impl;
  G_OBJECT_CLASS(gst_dtt_overlay_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_overlay_class_init(GstDttOverlayClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_overlay_debug, "dttoverlay", 0, "dtt detection overlay");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  g_object_class_install_property(gobject, PROP_MODEL,
      g_param_spec_string("model", "Model", "Optional model file, needed to draw template features and pose axes",
                          nullptr, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_LABELS,
      g_param_spec_boolean("draw-labels", "Draw labels", "Write the object name and score above each box", TRUE,
                           DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_FEATURES,
      g_param_spec_boolean("draw-features", "Draw features",
                           "Draw the matched template's features, coloured by orientation (needs model)", FALSE,
                           DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_POSE,
      g_param_spec_boolean("draw-pose", "Draw pose", "Draw the pose axes when a detection has a pose (needs model)",
                           TRUE, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_DRAW,
      g_param_spec_flags("draw", "Draw",
                         "What to draw, combinable: box, rbox, contour, label, features, pose (e.g. "
                         "draw=contour+rbox+label); the draw-* booleans set one flag each",
                         drawFlagsType(), dtt::kDrawDefault, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_THICKNESS,
      g_param_spec_int("thickness", "Thickness", "Line thickness in pixels", 1, 32, 2, DTT_PARAM_PLAYING));
  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_DRAW_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT detection overlay", "Filter/Effect/Video",
      "Draws dtt detections (boxes, labels, scores, template features, pose axes) on the frames. Example: "
      "gst-launch-1.0 ... ! dttnms ! dttoverlay model=part.dtt draw-features=true ! videoconvert ! autovideosink",
      "gst-dtt developers");
  GST_BASE_TRANSFORM_CLASS(klass)->start = start;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = transformFrameIp;
  gst_type_mark_as_plugin_api(drawFlagsType(), static_cast<GstPluginAPIFlags>(0));
}

static void gst_dtt_overlay_init(GstDttOverlay* self) {
  self->impl = new DttOverlayImpl();
}
