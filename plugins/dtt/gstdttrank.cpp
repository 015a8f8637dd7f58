/**
 * SECTION:element-dttrank
 * @title: dttrank
 *
 * Ranks the objects before matching (Mercier et al., WACV 2017): a small CNN (an ONNX network
 * run by OpenCV's dnn module, with a ranker descriptor made by tools/dtt-rank-train) scores how
 * likely each object is in a region, and the element attaches one ranking meta
 * (dtt/gst/ranking_meta.h) per region, best first. A dttmatch downstream with search=first-match
 * tries the objects in that order and stops at the first that passes; search=ranked matches in
 * each region only the objects its ranking lists. Regions are the upstream region-of-interest
 * metas (a detector's boxes, dttlearn's region...), the whole frame, or (regions=proposals)
 * class-agnostic proposals of the engine: a few templates of every object of `model`, chosen to
 * cover its views, matched over the frame at a low threshold (dtt/proposals.hpp). The proposals
 * need the frame's maps, so the element then attaches them as dttgradient does, and dttmatch
 * downstream reuses them.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttrank network=lmo-rank.json ! dttgradient ! dttmatch model=lmo.dtt search=first-match ! dttnms ! fakesink
 * ]|
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttrank network=lmo-rank.json regions=proposals model=lmo.dtt ! dttmatch model=lmo.dtt search=first-match ! dttnms ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "model_cache.hpp"
#include "pyramid_meta.hpp"
#include "video_mat.hpp"

#include "dtt/gst/ranking_meta.h"
#include "dtt/proposals.hpp"
#include "dtt/rank.hpp"

#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <new>
#include <sstream>

GST_DEBUG_CATEGORY_STATIC(dtt_rank_debug);
#define GST_CAT_DEFAULT dtt_rank_debug

namespace {

enum class RegionSource { Auto = 0, Roi = 1, Frame = 2, Proposals = 3 };

struct Settings {
  std::string network, objects, roi_type, model;
  guint top_k = 0;
  double min_score = 0;
  RegionSource regions = RegionSource::Auto;
  guint max_regions = 16;
  dtt::ProposalOptions proposals;
};

struct DttRankImpl {
  Settings s;                            // under the object lock
  std::shared_ptr<dtt::Ranker> ranker;   // set in start(), read by the streaming thread
  std::shared_ptr<const dtt::RegionProposer> proposer;  // regions=proposals, set in start()
  std::unique_ptr<dtt::PyramidBuilder> builder;         // streaming thread only
  std::vector<std::string> object_list;  // parsed `objects`
  std::atomic<guint64> frames{0}, regions{0};
  std::atomic<double> rank_ms{0};
  // Said once a run: proposals without their colour check (a frame without colour), and
  // regions=proposals set after the start (no proposer made).
  bool warned_color = false, warned_late = false;  // streaming thread only
};

}  // namespace

struct GstDttRank {
  GstVideoFilter parent;
  DttRankImpl* impl;
};
struct GstDttRankClass {
  GstVideoFilterClass parent_class;
};

G_DEFINE_TYPE(GstDttRank, gst_dtt_rank, GST_TYPE_VIDEO_FILTER)
#define DTT_RANK(o) (reinterpret_cast<GstDttRank*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttrank, "dttrank", GST_RANK_NONE, gst_dtt_rank_get_type())

enum {
  PROP_0,
  PROP_NETWORK,
  PROP_OBJECTS,
  PROP_TOP_K,
  PROP_MIN_SCORE,
  PROP_REGIONS,
  PROP_ROI_TYPE,
  PROP_MAX_REGIONS,
  PROP_MODEL,
  PROP_PROPOSAL_TEMPLATES,
  PROP_PROPOSAL_THRESHOLD,
  PROP_PROPOSAL_COLOR_CHECK,
  PROP_PROPOSALS,
  PROP_FRAMES,
  PROP_REGIONS_RANKED,
  PROP_RANK_MS,
};

namespace {

GType regionSourceType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(RegionSource::Auto), "The upstream region-of-interest metas, else the whole frame", "auto"},
      {static_cast<gint>(RegionSource::Roi), "The upstream region-of-interest metas only (none: no ranking)", "roi"},
      {static_cast<gint>(RegionSource::Frame), "The whole frame as one region", "frame"},
      {static_cast<gint>(RegionSource::Proposals),
       "Class-agnostic proposals of the engine (needs model, set before READY->PAUSED; the whole frame when there are "
       "none)",
       "proposals"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttRankRegions", values));
  return type;
}

std::vector<std::string> splitNames(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const size_t a = item.find_first_not_of(" \t"), b = item.find_last_not_of(" \t");
    if (a != std::string::npos) out.push_back(item.substr(a, b - a + 1));
  }
  return out;
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  DttRankImpl* impl = DTT_RANK(object)->impl;
  GST_OBJECT_LOCK(object);
  Settings& s = impl->s;
  auto str = [&]() { return std::string(g_value_get_string(value) ? g_value_get_string(value) : ""); };
  switch (id) {
    case PROP_NETWORK: s.network = str(); break;
    case PROP_OBJECTS: s.objects = str(); break;
    case PROP_TOP_K: s.top_k = g_value_get_uint(value); break;
    case PROP_MIN_SCORE: s.min_score = g_value_get_double(value); break;
    case PROP_REGIONS: s.regions = static_cast<RegionSource>(g_value_get_enum(value)); break;
    case PROP_ROI_TYPE: s.roi_type = str(); break;
    case PROP_MAX_REGIONS: s.max_regions = g_value_get_uint(value); break;
    case PROP_MODEL: s.model = str(); break;
    case PROP_PROPOSAL_TEMPLATES: s.proposals.templates_per_object = static_cast<int>(g_value_get_uint(value)); break;
    case PROP_PROPOSAL_THRESHOLD: s.proposals.threshold = static_cast<float>(g_value_get_double(value)); break;
    case PROP_PROPOSAL_COLOR_CHECK: s.proposals.color_check = static_cast<float>(g_value_get_double(value)); break;
    case PROP_PROPOSALS: s.proposals.max_regions = static_cast<int>(g_value_get_uint(value)); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttRankImpl* impl = DTT_RANK(object)->impl;
  GST_OBJECT_LOCK(object);
  const Settings& s = impl->s;
  auto setStr = [&](const std::string& v) { g_value_set_string(value, v.empty() ? nullptr : v.c_str()); };
  switch (id) {
    case PROP_NETWORK: setStr(s.network); break;
    case PROP_OBJECTS: setStr(s.objects); break;
    case PROP_TOP_K: g_value_set_uint(value, s.top_k); break;
    case PROP_MIN_SCORE: g_value_set_double(value, s.min_score); break;
    case PROP_REGIONS: g_value_set_enum(value, static_cast<gint>(s.regions)); break;
    case PROP_ROI_TYPE: setStr(s.roi_type); break;
    case PROP_MAX_REGIONS: g_value_set_uint(value, s.max_regions); break;
    case PROP_MODEL: setStr(s.model); break;
    case PROP_PROPOSAL_TEMPLATES: g_value_set_uint(value, static_cast<guint>(s.proposals.templates_per_object)); break;
    case PROP_PROPOSAL_THRESHOLD: g_value_set_double(value, s.proposals.threshold); break;
    case PROP_PROPOSAL_COLOR_CHECK: g_value_set_double(value, s.proposals.color_check); break;
    case PROP_PROPOSALS: g_value_set_uint(value, static_cast<guint>(s.proposals.max_regions)); break;
    case PROP_FRAMES: g_value_set_uint64(value, impl->frames.load()); break;
    case PROP_REGIONS_RANKED: g_value_set_uint64(value, impl->regions.load()); break;
    case PROP_RANK_MS: g_value_set_double(value, impl->rank_ms.load()); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

// The network loads here, at READY->PAUSED: a missing or malformed file fails the state change
// with an error naming it, never mid-stream.
gboolean start(GstBaseTransform* trans) {
  DttRankImpl* impl = DTT_RANK(trans)->impl;
  return dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
    GST_OBJECT_LOCK(trans);
    const std::string path = impl->s.network, objects = impl->s.objects, model_path = impl->s.model;
    const bool proposals = impl->s.regions == RegionSource::Proposals;
    const dtt::ProposalOptions popt = impl->s.proposals;
    GST_OBJECT_UNLOCK(trans);
    // Inside dttdetect without a network, the bin makes it a pass-through: nothing to load.
    if (path.empty() && gst_base_transform_is_passthrough(trans)) return TRUE;
    std::shared_ptr<dtt::Ranker> ranker = dttLoadRanker(GST_ELEMENT(trans), path);
    if (!ranker) return FALSE;
    const std::vector<std::string> list = splitNames(objects);
    std::string unknown;
    for (const std::string& o : list) {
      const auto& known = ranker->description().objects;
      if (std::find(known.begin(), known.end(), o) == known.end()) unknown += (unknown.empty() ? "" : ", ") + o;
    }
    if (!unknown.empty()) {
      GST_ELEMENT_ERROR(trans, RESOURCE, SETTINGS, ("Ranking network \"%s\" has no prototype for: %s.", path.c_str(),
                                                    unknown.c_str()), ("objects=\"%s\"", objects.c_str()));
      return FALSE;
    }
    // regions=proposals: the proposing templates are chosen once, here (a fraction of a second).
    std::shared_ptr<const dtt::RegionProposer> proposer;
    if (proposals) {
      if (model_path.empty()) {
        GST_ELEMENT_ERROR(trans, RESOURCE, NOT_FOUND, ("regions=proposals needs a model."),
                          ("set the \"model\" property to the model file whose templates propose the regions"));
        return FALSE;
      }
      std::shared_ptr<const dtt::Model> model;
      try {
        model = dttLoadModelShared(model_path);
      } catch (const std::exception& e) {
        GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_READ, ("Could not load model \"%s\".", model_path.c_str()),
                          ("%s", e.what()));
        return FALSE;
      }
      try {
        proposer = std::make_shared<const dtt::RegionProposer>(*model, popt);
      } catch (const std::invalid_argument& e) {
        GST_ELEMENT_ERROR(trans, RESOURCE, SETTINGS, ("Bad proposal settings."), ("%s", e.what()));
        return FALSE;
      }
      GST_INFO_OBJECT(trans, "proposals from %zu templates of %s", proposer->model().templates.size(),
                      model_path.c_str());
    }
    GST_OBJECT_LOCK(trans);
    impl->ranker = std::move(ranker);
    impl->object_list = list;
    impl->proposer = std::move(proposer);
    GST_OBJECT_UNLOCK(trans);
    impl->frames = 0;
    impl->warned_color = impl->warned_late = false;
    impl->regions = 0;
    return TRUE;
  });
}

gboolean stop(GstBaseTransform* trans) {
  DttRankImpl* impl = DTT_RANK(trans)->impl;
  GST_OBJECT_LOCK(trans);
  impl->ranker.reset();
  impl->proposer.reset();
  GST_OBJECT_UNLOCK(trans);
  impl->builder.reset();
  return TRUE;
}

// The upstream ROI metas (of `roi_type` when set) that are not rankings' own, clipped to the frame.
std::vector<cv::Rect2d> roiRegions(GstBuffer* buf, const std::string& roi_type, int w, int h, guint max) {
  std::vector<cv::Rect2d> out;
  gpointer state = nullptr;
  const GQuark want = roi_type.empty() ? 0 : g_quark_from_string(roi_type.c_str());
  while (GstMeta* meta = gst_buffer_iterate_meta_filtered(buf, &state, GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE)) {
    const auto* roi = reinterpret_cast<GstVideoRegionOfInterestMeta*>(meta);
    if (want && roi->roi_type != want) continue;
    const cv::Rect2d r = cv::Rect2d(roi->x, roi->y, roi->w, roi->h) & cv::Rect2d(0, 0, w, h);
    if (r.width >= 1 && r.height >= 1) out.push_back(r);
    if (out.size() >= max) break;
  }
  return out;
}

// regions=proposals: the proposer's regions of the frame, from its maps (attached upstream, else
// built here and attached for dttmatch downstream).
std::vector<cv::Rect2d> proposedRegions(GstElement* el, DttRankImpl& impl, const dtt::RegionProposer& proposer,
                                        const GstVideoFrame& frame, const cv::Mat& bgr) {
  const dtt::Params& params = proposer.model().params;
  const bool wanted = proposer.options().color_check > 0 && !proposer.options().coarse;
  const bool color = wanted && !bgr.empty();
  if (wanted && !color && !impl.warned_color) {
    GST_ELEMENT_WARNING(el, STREAM, FORMAT, ("The frames have no usable colour: proposals without their colour check."),
                        ("format %s", GST_VIDEO_INFO_NAME(&frame.info)));
    impl.warned_color = true;
  }
  GstBuffer* buf = frame.buffer;
  std::shared_ptr<const dtt::FeaturePyramid> pyr = dttAttachedPyramid(buf, &frame.info, params, false);
  if (pyr && color && pyr->color_map.empty()) pyr.reset();  // built again with the colour map
  if (!pyr) {
    if (!impl.builder || !impl.builder->params().sameMaps(params)) impl.builder = std::make_unique<dtt::PyramidBuilder>(params);
    impl.builder->setColorMaps(color);
    pyr = impl.builder->build(dttAnalysisImage(frame), nullptr, color ? bgr : cv::Mat());
    dttPyramidMeta().attach(buf, pyr);
  }
  std::vector<cv::Rect2d> boxes;
  for (const dtt::Proposal& p : proposer.propose(*pyr, dtt::defaults::kThreads, nullptr, color))
    boxes.push_back(p.box);
  return boxes;
}

GstFlowReturn transformFrameIp(GstVideoFilter* filter, GstVideoFrame* frame) {
  DttRankImpl* impl = DTT_RANK(filter)->impl;
  return dttGuard(GST_ELEMENT(filter), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(filter);
    const Settings s = impl->s;
    const std::shared_ptr<dtt::Ranker> ranker = impl->ranker;
    const std::vector<std::string> objects = impl->object_list;
    const std::shared_ptr<const dtt::RegionProposer> proposer = impl->proposer;
    GST_OBJECT_UNLOCK(filter);
    if (!ranker) return GST_FLOW_OK;
    const int w = GST_VIDEO_FRAME_WIDTH(frame), h = GST_VIDEO_FRAME_HEIGHT(frame);
    GstBuffer* buf = frame->buffer;
    const bool proposing = s.regions == RegionSource::Proposals && proposer;
    if (s.regions == RegionSource::Proposals && !proposer && !impl->warned_late) {
      GST_WARNING_OBJECT(filter, "regions=proposals set after the start: ranking the ROI metas or the whole frame");
      impl->warned_late = true;
    }
    const auto t0 = std::chrono::steady_clock::now();
    // The colour image only when something is ranked (proposals need it first).
    cv::Mat bgr = proposing ? dttColorImage(*frame) : cv::Mat();
    std::vector<cv::Rect2d> boxes;
    if (proposing) {
      boxes = proposedRegions(GST_ELEMENT(filter), *impl, *proposer, *frame, bgr);
    } else if (s.regions != RegionSource::Frame) {
      boxes = roiRegions(buf, s.roi_type, w, h, std::max(1u, s.max_regions));
    }
    const bool whole = boxes.empty() && s.regions != RegionSource::Roi;
    if (whole) boxes.push_back(cv::Rect2d());  // empty: the whole frame
    if (boxes.empty()) return GST_FLOW_OK;
    if (!proposing) bgr = dttColorImage(*frame);
    const cv::Mat image = bgr.empty() ? dttAnalysisImage(*frame) : bgr;  // GRAY8: the network sees grey
    std::vector<std::vector<dtt::ObjectScore>> ranked = ranker->rank(image, boxes, objects);
    impl->rank_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    for (size_t i = 0; i < boxes.size(); ++i) {
      dtt::trimRanking(ranked[i], static_cast<int>(s.top_k), s.min_score);
      std::vector<const gchar*> names;
      std::vector<gdouble> scores;
      for (const dtt::ObjectScore& o : ranked[i]) {
        names.push_back(o.object.c_str());
        scores.push_back(o.score);
      }
      GstVideoRectangle rect{static_cast<gint>(std::lround(boxes[i].x)), static_cast<gint>(std::lround(boxes[i].y)),
                             static_cast<gint>(std::lround(boxes[i].width)), static_cast<gint>(std::lround(boxes[i].height))};
      if (!dtt_buffer_add_ranking(buf, whole ? nullptr : &rect, names.data(), scores.data(),
                                  static_cast<guint>(names.size()))) {
        GST_ELEMENT_ERROR(filter, STREAM, FAILED, ("Could not attach the ranking meta."), (nullptr));
        return GST_FLOW_ERROR;
      }
      GST_LOG_OBJECT(filter, "region %zu: %s first (%.3f)", i, names.empty() ? "none" : names[0],
                     scores.empty() ? 0.0 : scores[0]);
    }
    ++impl->frames;
    impl->regions += boxes.size();
    return GST_FLOW_OK;
  });
}

void finalize(GObject* object) {
  delete DTT_RANK(object)->impl;
  G_OBJECT_CLASS(gst_dtt_rank_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_rank_class_init(GstDttRankClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_rank_debug, "dttrank", 0, "dtt object ranking");
  dtt_ranking_meta_register();
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  const Settings d;
  g_object_class_install_property(gobject, PROP_NETWORK,
      g_param_spec_string("network", "Network",
                          "Ranker descriptor (.json next to its .onnx network, from tools/dtt-rank-train). Loaded at "
                          "READY->PAUSED",
                          nullptr, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_OBJECTS,
      g_param_spec_string("objects", "Objects",
                          "Comma-separated object names to rank (empty = every object the network knows); the scores "
                          "are a softmax over these",
                          nullptr, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_TOP_K,
      g_param_spec_uint("top-k", "Top k", "Objects kept per ranking, best first (0 = all)", 0, G_MAXUINT, d.top_k,
                        DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MIN_SCORE,
      g_param_spec_double("min-score", "Minimum score", "Objects scoring less (softmax, 0..1) are left out", 0.0, 1.0,
                          d.min_score, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_REGIONS,
      g_param_spec_enum("regions", "Regions",
                        "What is ranked: upstream region-of-interest metas, the whole frame or the engine's proposals",
                        regionSourceType(), static_cast<gint>(d.regions), DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_ROI_TYPE,
      g_param_spec_string("roi-type", "ROI type", "Only region-of-interest metas of this type (empty = any)", nullptr,
                          DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MAX_REGIONS,
      g_param_spec_uint("max-regions", "Max regions", "At most this many regions a frame, in meta order", 1, 1024,
                        d.max_regions, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MODEL,
      g_param_spec_string("model", "Model",
                          "regions=proposals: the model file whose templates propose the regions (the one dttmatch "
                          "matches). Loaded at READY->PAUSED",
                          nullptr, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_PROPOSAL_TEMPLATES,
      g_param_spec_uint("proposal-templates", "Proposal templates",
                        "regions=proposals: templates per object that propose, chosen to cover its views (0 = all, "
                        "slow)",
                        0, 100000,
                        static_cast<guint>(d.proposals.templates_per_object), DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_PROPOSAL_THRESHOLD,
      g_param_spec_double("proposal-threshold", "Proposal threshold",
                          "regions=proposals: the score (percent) a proposing detection needs", 0.0, 100.0,
                          d.proposals.threshold, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_PROPOSAL_COLOR_CHECK,
      g_param_spec_double("proposal-color-check", "Proposal colour check",
                          "regions=proposals: colour agreement (0..1) a proposing detection needs (0 = off)", 0.0, 1.0,
                          d.proposals.color_check, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_PROPOSALS,
      g_param_spec_uint("proposals", "Proposals",
                        "regions=proposals: at most this many regions a frame, the best after an overlap "
                        "suppression across objects",
                        1, 1024, static_cast<guint>(d.proposals.max_regions), DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_FRAMES,
      g_param_spec_uint64("frames-ranked", "Frames ranked", "Frames that got rankings", 0, G_MAXUINT64, 0,
                          DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_REGIONS_RANKED,
      g_param_spec_uint64("regions-ranked", "Regions ranked", "Regions ranked so far", 0, G_MAXUINT64, 0,
                          DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_RANK_MS,
      g_param_spec_double("rank-ms", "Rank ms", "The last frame's ranking time (proposals and network), milliseconds", 0, G_MAXDOUBLE, 0,
                          DTT_PARAM_STATS));
  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_ANALYSIS_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT object ranking", "Filter/Analyzer/Video",
      "Ranks which objects are likely in each region (a small CNN) and attaches ranking metas for dttmatch "
      "search=first-match or ranked. Example: gst-launch-1.0 ... ! dttrank network=lmo-rank.json ! dttgradient ! "
      "dttmatch model=lmo.dtt search=first-match ! fakesink",
      "gst-dtt developers");
  trans->start = start;
  trans->stop = stop;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = transformFrameIp;
  gst_type_mark_as_plugin_api(regionSourceType(), static_cast<GstPluginAPIFlags>(0));
}

static void gst_dtt_rank_init(GstDttRank* self) {
  self->impl = new DttRankImpl();
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
}
