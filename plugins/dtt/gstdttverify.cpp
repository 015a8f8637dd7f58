/**
 * SECTION:element-dttverify
 * @title: dttverify
 *
 * Verifies the detections dttmatch attached with the object ranker (the network dttrank runs):
 * each detection's score gains weight * ln(p), p the probability the network gives the
 * detection's object in a crop around its box, and the detections that fall under `threshold`
 * lose their region-of-interest meta. The network sees colour and texture, which sparse gradient
 * templates do not: on LM-O it lifts DTT-OPT's mean AP@0.5 from 0.198 to 0.274 (docs/DTT.md). It
 * costs one network crop per detection, so put it after dttnms, on the few detections left
 * (dttnms max-per-object=3 bounds them). The small networks made for this, lmo-rank-48.json
 * and lmo-rank-fast.json, take about 0.14 and 0.26 ms a crop on one core (the 96 px
 * lmo-rank.json 1.2-1.4 ms) for nearly the same AP (models/rank/README.md). Detections
 * of objects the network has no prototype for, and ROIs of other elements, are left alone. The
 * scores change in place: the metas keep their order.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=lmo.dtt threshold=85 ! dttnms max-per-object=3 ! dttverify network=lmo-rank-48.json threshold=85 ! dttjson location=- ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "model_cache.hpp"
#include "video_mat.hpp"

#include "dtt/defaults.hpp"
#include "dtt/gst/detections.hpp"
#include "dtt/verify.hpp"

#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>

#include <atomic>
#include <memory>
#include <new>
#include <unordered_set>

GST_DEBUG_CATEGORY_STATIC(dtt_verify_debug);
#define GST_CAT_DEFAULT dtt_verify_debug

namespace {

struct Settings {
  std::string network;
  dtt::VerifyOptions options;
  Settings() { options.threshold = dtt::defaults::kThreshold; }
};

struct DttVerifyImpl {
  Settings s;                           // under the object lock
  std::shared_ptr<dtt::Ranker> ranker;  // set in start(), read by the streaming thread
  std::atomic<guint64> verified{0}, dropped{0};
  std::atomic<double> verify_ms{0};
};

}  // namespace

struct GstDttVerify {
  GstVideoFilter parent;
  DttVerifyImpl* impl;
};
struct GstDttVerifyClass {
  GstVideoFilterClass parent_class;
};

G_DEFINE_TYPE(GstDttVerify, gst_dtt_verify, GST_TYPE_VIDEO_FILTER)
#define DTT_VERIFY(o) (reinterpret_cast<GstDttVerify*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttverify, "dttverify", GST_RANK_NONE, gst_dtt_verify_get_type())

enum { PROP_0, PROP_NETWORK, PROP_WEIGHT, PROP_THRESHOLD, PROP_VERIFIED, PROP_DROPPED, PROP_VERIFY_MS };

namespace {

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  DttVerifyImpl* impl = DTT_VERIFY(object)->impl;
  GST_OBJECT_LOCK(object);
  Settings& s = impl->s;
  switch (id) {
    case PROP_NETWORK: s.network = g_value_get_string(value) ? g_value_get_string(value) : ""; break;
    case PROP_WEIGHT: s.options.weight = g_value_get_double(value); break;
    case PROP_THRESHOLD: s.options.threshold = static_cast<float>(g_value_get_double(value)); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttVerifyImpl* impl = DTT_VERIFY(object)->impl;
  GST_OBJECT_LOCK(object);
  const Settings& s = impl->s;
  switch (id) {
    case PROP_NETWORK: g_value_set_string(value, s.network.empty() ? nullptr : s.network.c_str()); break;
    case PROP_WEIGHT: g_value_set_double(value, s.options.weight); break;
    case PROP_THRESHOLD: g_value_set_double(value, s.options.threshold); break;
    case PROP_VERIFIED: g_value_set_uint64(value, impl->verified); break;
    case PROP_DROPPED: g_value_set_uint64(value, impl->dropped); break;
    case PROP_VERIFY_MS: g_value_set_double(value, impl->verify_ms); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

// The network loads here, at READY->PAUSED: a missing or malformed file fails the state change
// with an error naming it, never mid-stream.
gboolean start(GstBaseTransform* trans) {
  DttVerifyImpl* impl = DTT_VERIFY(trans)->impl;
  return dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
    GST_OBJECT_LOCK(trans);
    const std::string path = impl->s.network;
    GST_OBJECT_UNLOCK(trans);
    std::shared_ptr<dtt::Ranker> ranker = dttLoadRanker(GST_ELEMENT(trans), path);
    if (!ranker) return FALSE;
    GST_OBJECT_LOCK(trans);
    impl->ranker = std::move(ranker);
    GST_OBJECT_UNLOCK(trans);
    impl->verified = 0;
    impl->dropped = 0;
    return TRUE;
  });
}

gboolean stop(GstBaseTransform* trans) {
  DttVerifyImpl* impl = DTT_VERIFY(trans)->impl;
  GST_OBJECT_LOCK(trans);
  impl->ranker.reset();
  GST_OBJECT_UNLOCK(trans);
  return TRUE;
}

// Sets a dttmatch ROI's score: the "dtt" structure's percent and the "detection" confidence.
void setScore(GstVideoRegionOfInterestMeta* roi, double score) {
  if (GstStructure* s = gst_video_region_of_interest_meta_get_param(roi, "dtt"))
    gst_structure_set(s, "score", G_TYPE_DOUBLE, score, nullptr);
  if (GstStructure* s = gst_video_region_of_interest_meta_get_param(roi, "detection"))
    gst_structure_set(s, "confidence", G_TYPE_DOUBLE, score / 100.0, nullptr);
}

GstFlowReturn transformFrameIp(GstVideoFilter* filter, GstVideoFrame* frame) {
  DttVerifyImpl* impl = DTT_VERIFY(filter)->impl;
  return dttGuard(GST_ELEMENT(filter), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(filter);
    const dtt::VerifyOptions options = impl->s.options;
    const std::shared_ptr<dtt::Ranker> ranker = impl->ranker;
    GST_OBJECT_UNLOCK(filter);
    if (!ranker) return GST_FLOW_OK;
    GstBuffer* buf = frame->buffer;
    const std::vector<DttDetection> dets = dtt::gst::dttDetections(buf);
    if (dets.empty()) return GST_FLOW_OK;
    std::vector<std::string> objects;
    std::vector<cv::Rect2d> boxes;
    std::vector<float> scores;
    for (const DttDetection& d : dets) {
      objects.emplace_back(d.object ? d.object : "");
      boxes.emplace_back(d.x, d.y, d.width, d.height);
      scores.push_back(static_cast<float>(d.score));
    }
    const cv::Mat bgr = dttColorImage(*frame);
    const cv::Mat image = bgr.empty() ? dttAnalysisImage(*frame) : bgr;  // GRAY8: the network sees grey
    dtt::VerifyStats st;
    const std::vector<float> verified = dtt::verifiedScores(objects, boxes, scores, *ranker, image, options, &st);
    std::unordered_set<GstMeta*> drop;
    for (size_t i = 0; i < dets.size(); ++i) {
      if (verified[i] == scores[i]) continue;
      if (options.threshold > 0 && verified[i] < options.threshold)
        drop.insert(reinterpret_cast<GstMeta*>(dets[i].meta));
      else
        setScore(dets[i].meta, verified[i]);
    }
    const size_t dropped = drop.size();
    dttRemoveMetas(buf, drop);
    impl->verified += static_cast<guint64>(st.crops);
    impl->dropped += dropped;
    impl->verify_ms = st.ms;
    GST_LOG_OBJECT(filter, "verified %d detections, dropped %zu (%.1f ms)", st.crops, dropped, st.ms);
    return GST_FLOW_OK;
  });
}

void finalize(GObject* object) {
  delete DTT_VERIFY(object)->impl;
  G_OBJECT_CLASS(gst_dtt_verify_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_verify_class_init(GstDttVerifyClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_verify_debug, "dttverify", 0, "dtt verification by the object ranker");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  const Settings d;
  g_object_class_install_property(gobject, PROP_NETWORK,
      g_param_spec_string("network", "Network",
                          "Ranker descriptor (.json next to its .onnx network, from tools/dtt-rank-train). Loaded at "
                          "READY->PAUSED",
                          nullptr, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_WEIGHT,
      g_param_spec_double("weight", "Weight",
                          "Score points per nat of the network's probability: score + weight * ln(p) (0 = scores "
                          "unchanged)",
                          0.0, 100.0, d.options.weight, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_THRESHOLD,
      g_param_spec_double("threshold", "Threshold",
                          "Detections whose verified score falls below it (percent) are removed; set it to "
                          "dttmatch's threshold (0 = keep all)",
                          0.0, 100.0, d.options.threshold, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_VERIFIED,
      g_param_spec_uint64("verified", "Verified", "Detections the network has seen so far", 0, G_MAXUINT64, 0,
                          DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_DROPPED,
      g_param_spec_uint64("dropped", "Dropped", "Detections removed so far (verified score under the threshold)", 0,
                          G_MAXUINT64, 0, DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_VERIFY_MS,
      g_param_spec_double("verify-ms", "Verify ms", "The last verified frame's time (crops and network), milliseconds",
                          0, G_MAXDOUBLE, 0, DTT_PARAM_STATS));
  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_ANALYSIS_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT verification", "Filter/Analyzer/Video",
      "Rescores dtt detections by the object ranker's probability of their object in their box and removes those "
      "that fall under the threshold. Example: gst-launch-1.0 ... ! dttmatch model=lmo.dtt ! dttnms ! dttverify "
      "network=lmo-rank-48.json ! fakesink",
      "gst-dtt developers");
  trans->start = start;
  trans->stop = stop;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = transformFrameIp;
}

static void gst_dtt_verify_init(GstDttVerify* self) {
  self->impl = new DttVerifyImpl();
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
}
