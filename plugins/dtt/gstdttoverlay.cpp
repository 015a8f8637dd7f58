/**
 * SECTION:element-dttoverlay
 * @title: dttoverlay
 *
 * Draws the detections on the picture: boxes, labels and scores and, optionally, the matched
 * template's features and the pose axes (both need the model). Works on BGR, BGRx, RGB, RGBx,
 * I420 and NV12 frames and respects their strides.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=part.dtt ! dttnms ! dttoverlay model=part.dtt draw-features=true ! videoconvert ! autovideosink
 * ]|
 */
#include "elements.hpp"
#include "model_cache.hpp"
#include "video_mat.hpp"

#include "dtt/gst/detections.hpp"

#include <gst/video/gstvideofilter.h>
#include <opencv2/imgproc.hpp>

#include <cstdio>

GST_DEBUG_CATEGORY_STATIC(dtt_overlay_debug);
#define GST_CAT_DEFAULT dtt_overlay_debug

struct DttOverlayImpl {
  std::string model_path;  // under the object lock, like the flags
  bool draw_labels = true;
  bool draw_features = false;
  bool draw_pose = true;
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

enum { PROP_0, PROP_MODEL, PROP_LABELS, PROP_FEATURES, PROP_POSE, PROP_THICKNESS };

namespace {

cv::Scalar objectColour(int object_id) {
  static const cv::Scalar palette[] = {{0, 255, 0}, {0, 128, 255}, {255, 0, 255}, {255, 255, 0},
                                       {0, 0, 255}, {255, 0, 0},   {0, 255, 255}, {128, 255, 128}};
  return palette[(object_id < 0 ? 0 : object_id) % 8];
}

cv::Point scaled(cv::Point2d p, double s) { return cv::Point(cvRound(p.x * s), cvRound(p.y * s)); }

void drawDetection(DttCanvas& canvas, const DttDetection& d, const dtt::Model* model, const DttOverlayImpl& opt) {
  const cv::Scalar colour = objectColour(d.object_id);
  const int th = opt.thickness;
  canvas.draw(colour, [&](cv::Mat& m, double s, const cv::Scalar& c) {
    cv::rectangle(m, scaled({double(d.x), double(d.y)}, s), scaled({double(d.x + d.width), double(d.y + d.height)}, s),
                  c, std::max(1, cvRound(th * s)));
  });
  if (opt.draw_labels) {
    char text[160];
    std::snprintf(text, sizeof text, "%s %.1f%%", d.object ? d.object : "?", d.score);
    const cv::Point at(d.x, std::max(12, d.y - 4));
    canvas.draw(colour, [&](cv::Mat& m, double s, const cv::Scalar& c) {
      cv::putText(m, text, scaled(at, s), cv::FONT_HERSHEY_SIMPLEX, 0.5 * s, c, std::max(1, cvRound(s + 0.4)),
                  cv::LINE_AA);
    });
  }
  if (!model || d.template_id < 0 || d.template_id >= static_cast<int>(model->templates.size())) return;
  const dtt::Template& t = model->templates[d.template_id];
  if (opt.draw_features && !t.levels.empty()) {
    for (const dtt::Feature& f : t.levels[0].features) {
      const cv::Point2d p(d.origin_x + f.x, d.origin_y + f.y);
      canvas.draw(objectColour(f.label + 1), [&](cv::Mat& m, double s, const cv::Scalar& c) {
        cv::circle(m, scaled(p, s), std::max(1, cvRound(2 * s)), c, cv::FILLED);
      });
    }
  }
  const dtt::Camera& cam = model->camera;
  if (opt.draw_pose && d.has_pose && cam.valid && d.t[2] > 0) {
    // Axes as long as half the box, at the object's depth.
    const double len = 0.5 * std::max(d.width, d.height) * d.t[2] / cam.fx;
    auto project = [&](const cv::Vec3d& p) {
      return cv::Point2d(cam.fx * p[0] / p[2] + cam.cx, cam.fy * p[1] / p[2] + cam.cy);
    };
    const cv::Vec3d o(d.t[0], d.t[1], d.t[2]);
    const cv::Point2d po = project(o);
    const cv::Scalar axis_colour[3] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
    for (int a = 0; a < 3; ++a) {
      const cv::Vec3d e = o + len * cv::Vec3d(d.R[a], d.R[3 + a], d.R[6 + a]);  // column a of R
      if (e[2] <= 0) continue;
      const cv::Point2d pe = project(e);
      canvas.draw(axis_colour[a], [&](cv::Mat& m, double s, const cv::Scalar& c) {
        cv::line(m, scaled(po, s), scaled(pe, s), c, std::max(1, cvRound(th * s)), cv::LINE_AA);
      });
    }
  }
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  DttOverlayImpl* impl = DTT_OVERLAY(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_MODEL: {
      const char* s = g_value_get_string(value);
      impl->model_path = s ? s : "";
      break;
    }
    case PROP_LABELS: impl->draw_labels = g_value_get_boolean(value); break;
    case PROP_FEATURES: impl->draw_features = g_value_get_boolean(value); break;
    case PROP_POSE: impl->draw_pose = g_value_get_boolean(value); break;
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
    case PROP_LABELS: g_value_set_boolean(value, impl->draw_labels); break;
    case PROP_FEATURES: g_value_set_boolean(value, impl->draw_features); break;
    case PROP_POSE: g_value_set_boolean(value, impl->draw_pose); break;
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
    if (dets.empty()) return GST_FLOW_OK;
    GST_OBJECT_LOCK(filter);
    const DttOverlayImpl opt = *impl;
    GST_OBJECT_UNLOCK(filter);
    DttCanvas canvas(*frame);
    for (const DttDetection& d : dets) drawDetection(canvas, d, opt.model.get(), opt);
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
}

static void gst_dtt_overlay_init(GstDttOverlay* self) {
  self->impl = new DttOverlayImpl();
}
