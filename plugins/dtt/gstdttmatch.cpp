/**
 * SECTION:element-dttmatch
 * @title: dttmatch
 *
 * Matches the templates of a model against each frame and attaches one
 * GstVideoRegionOfInterestMeta per detection: roi_type is the object name, a "detection"
 * structure follows DL Streamer's layout and a "dtt" structure carries template, score,
 * rotation, scale, view and pose. It reuses the pyramid meta of an upstream dttgradient when
 * its parameters fit the model, and computes the maps itself otherwise. Works in place and only
 * maps frames for reading. The model can be swapped while PLAYING without dropping frames.
 * Linked straight to a dttnms, it hands its raw matches over in one internal meta instead, and
 * dttnms attaches the ROI metas of the detections it keeps (a pad probe on that one link sees
 * no ROIs).
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=part.dtt threshold=80 ! dttnms ! dttjson location=- ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "model_cache.hpp"
#include "pyramid_meta.hpp"
#include "raw_matches_meta.hpp"
#include "video_mat.hpp"

#include "dtt/gst/detections.hpp"
#include "dtt/gst/ranking_meta.h"
#include "dtt/rank.hpp"
#include "dtt/defaults.hpp"
#include "dtt/matcher.hpp"
#include "dtt/refine.hpp"

#include <gst/video/gstvideofilter.h>

#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

GST_DEBUG_CATEGORY_STATIC(dtt_match_debug);
#define GST_CAT_DEFAULT dtt_match_debug

namespace {

struct Loaded {
  std::shared_ptr<const dtt::Model> model;
  std::shared_ptr<const dtt::Matcher> matcher;
};

// What identifies one version of a file: a rename over it (atomic saves) changes the inode, an
// in-place write the size or the modification time.
struct FileVersion {
  bool exists = false;
  dev_t device = 0;
  ino_t inode = 0;
  off_t size = 0;
  struct timespec mtime {};
  bool operator==(const FileVersion& o) const {
    return exists == o.exists && device == o.device && inode == o.inode && size == o.size &&
           mtime.tv_sec == o.mtime.tv_sec && mtime.tv_nsec == o.mtime.tv_nsec;
  }
  bool operator!=(const FileVersion& o) const { return !(*this == o); }
};

FileVersion versionOf(const std::string& path) {
  FileVersion v;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return v;
  v.exists = true;
  v.device = st.st_dev;
  v.inode = st.st_ino;
  v.size = st.st_size;
  v.mtime = st.st_mtim;
  return v;
}

// The watch-model thread: polls the model file and swaps in each new version that loads.
struct ModelWatcher {
  std::mutex mutex;
  std::condition_variable wake;
  bool quit = false;
  std::thread thread;
};

}  // namespace

struct DttMatchImpl {
  // Settings, under the object lock.
  std::string model_path;
  float threshold = dtt::defaults::kThreshold;
  float color_check = dtt::defaults::kColorCheck;
  int max_detections = 0;        // raw matches, before any NMS
  guint interval = 1;
  int threads = dtt::defaults::kThreads;
  dtt::MatchMethod method = dtt::MatchMethod::Auto;
  dtt::SearchMode search = dtt::SearchMode::All;
  float rank_confidence = dtt::defaults::kRankConfidence;
  bool calibrated = true;
  int cascade_best = dtt::defaults::kCascadeBest;
  dtt::RefineOptions refine;
  bool contour = false;
  std::string objects;           // comma list of names, empty = all
  Loaded loaded;                 // swapped as a whole under the lock
  std::vector<int> object_ids;   // `objects` resolved against loaded.model
  bool started = false;
  // Streaming thread only.
  guint64 frame = 0;
  bool warned_own_maps = false;
  bool warned_no_color = false;
  // Statistics.
  std::atomic<guint64> own_pyramids{0};
  std::atomic<guint64> shared_pyramids{0};
  std::atomic<guint64> swaps{0};
  std::atomic<guint64> objects_matched{0};
  std::unique_ptr<dtt::PyramidBuilder> builder;  // streaming thread only; reuses frame buffers
  // watch-model.
  bool watch = false;
  guint watch_interval_ms = 500;
  std::unique_ptr<ModelWatcher> watcher;
  std::atomic<guint64> reload_failures{0};
};

struct GstDttMatch {
  GstVideoFilter parent;
  DttMatchImpl* impl;
};
struct GstDttMatchClass {
  GstVideoFilterClass parent_class;
};

G_DEFINE_TYPE(GstDttMatch, gst_dtt_match, GST_TYPE_VIDEO_FILTER)
#define DTT_MATCH(o) (reinterpret_cast<GstDttMatch*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttmatch, "dttmatch", GST_RANK_NONE, gst_dtt_match_get_type())

enum {
  PROP_0, PROP_MODEL, PROP_THRESHOLD, PROP_COLOR_CHECK, PROP_MAX_DETECTIONS, PROP_INTERVAL, PROP_THREADS, PROP_OBJECTS,
  PROP_OWN_PYRAMIDS, PROP_SHARED_PYRAMIDS, PROP_SWAPS, PROP_METHOD, PROP_CALIBRATED, PROP_REFINE, PROP_MIN_FIT,
  PROP_CONTOUR, PROP_SEARCH, PROP_RANK_CONFIDENCE, PROP_OBJECTS_MATCHED, PROP_WATCH_MODEL, PROP_WATCH_INTERVAL, PROP_RELOAD_FAILURES,
  PROP_CASCADE_BEST
};

namespace {

// The enum values are dtt::MatchMethod's.
GType matchMethodType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(dtt::MatchMethod::Auto), "The model's DTT-OPT cascades where it has them, else exhaustive",
       "auto"},
      {static_cast<gint>(dtt::MatchMethod::Exhaustive), "Every template everywhere (ignores cascades; to compare)",
       "exhaustive"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttMatchMethod", values));
  return type;
}

// The enum values are dtt::SearchMode's.
GType searchModeType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(dtt::SearchMode::All), "Every object at once: all their detections (best-match search)",
       "all"},
      {static_cast<gint>(dtt::SearchMode::FirstMatch),
       "The objects one after the other, in the order of the objects property (the model's when empty), stopping "
       "at the first with a detection",
       "first-match"},
      {static_cast<gint>(dtt::SearchMode::Ranked),
       "Per region of the ranking meta, the objects its ranking lists (dttrank top-k); every object without one",
       "ranked"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttSearchMode", values));
  return type;
}

// The enum values are dtt::RefineMode's.
GType refineModeType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(dtt::RefineMode::None), "Template grid positions, angles and scales", "none"},
      {static_cast<gint>(dtt::RefineMode::Fast), "Refined on up to 128 edge points (about 1 ms a part)", "fast"},
      {static_cast<gint>(dtt::RefineMode::Full), "Refined on every edge point to convergence (about 4.5 ms a part)",
       "full"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttRefineMode", values));
  return type;
}

Loaded load(const std::string& path) {
  Loaded l;
  l.model = dttLoadModelShared(path);
  l.matcher = std::make_shared<const dtt::Matcher>(l.model);
  return l;
}

// Puts a loaded model in place for the next frame, under the lock. False (with a warning) when
// it lacks an object of the objects property: the previous model stays.
bool install(GstDttMatch* self, Loaded l, const std::string& path) {
  DttMatchImpl* impl = self->impl;
  GST_OBJECT_LOCK(self);
  std::vector<int> ids;
  std::string err;
  if (!l.model->objectIds(impl->objects, ids, err)) {
    const std::string objects = impl->objects;
    GST_OBJECT_UNLOCK(self);
    GST_ELEMENT_WARNING(self, RESOURCE, SETTINGS, ("Kept the previous model: \"%s\" does not fit.", path.c_str()),
                        ("%s (objects=%s)", err.c_str(), objects.c_str()));
    return false;
  }
  impl->loaded = std::move(l);
  impl->object_ids = ids;
  impl->model_path = path;
  GST_OBJECT_UNLOCK(self);
  ++impl->swaps;
  return true;
}

// Hot swap while running: load in the caller's thread (streaming goes on with the old model),
// then swap under the lock. A bad file keeps the old model and warns.
void swapModel(GstDttMatch* self, const std::string& path) {
  try {
    if (install(self, load(path), path)) GST_INFO_OBJECT(self, "swapped in model %s", path.c_str());
  } catch (const std::exception& e) {
    ++self->impl->reload_failures;
    GST_ELEMENT_WARNING(self, RESOURCE, OPEN_READ, ("Kept the previous model: could not load \"%s\".", path.c_str()),
                        ("%s", e.what()));
  }
}

// watch-model: every interval, a new version of the file is loaded in this thread and swapped in
// between two frames. Only complete files load (the reader checks the size and the CRC of the
// whole payload), and a version that changes while it is read is dropped and read again on the
// next tick, so a torn file is never used. A version that fails keeps the old model and warns
// once.
void watchLoop(GstDttMatch* self, FileVersion seen) {
  DttMatchImpl* impl = self->impl;
  ModelWatcher& w = *impl->watcher;
  FileVersion failed;
  std::unique_lock<std::mutex> lock(w.mutex);
  for (;;) {
    GST_OBJECT_LOCK(self);
    const std::string path = impl->model_path;
    const auto interval = std::chrono::milliseconds(impl->watch_interval_ms);
    GST_OBJECT_UNLOCK(self);
    if (w.wake.wait_for(lock, interval, [&] { return w.quit; })) return;
    lock.unlock();
    const FileVersion now = versionOf(path);
    if (now.exists && now != seen && now != failed) {
      try {
        Loaded l = load(path);
        if (versionOf(path) != now) {
          GST_DEBUG_OBJECT(self, "%s changed while it was read; reading it again", path.c_str());
        } else {
          seen = now;
          if (install(self, std::move(l), path)) {
            GST_INFO_OBJECT(self, "reloaded %s", path.c_str());
            gst_element_post_message(GST_ELEMENT(self),
                gst_message_new_element(GST_OBJECT(self),
                                        gst_structure_new("dttmatch-model-reloaded", "location", G_TYPE_STRING,
                                                          path.c_str(), "swaps", G_TYPE_UINT64, impl->swaps.load(),
                                                          nullptr)));
          }
        }
      } catch (const std::exception& e) {
        if (versionOf(path) == now) {  // not a file caught mid-write: say so, once for this version
          failed = now;
          ++impl->reload_failures;
          GST_ELEMENT_WARNING(self, RESOURCE, OPEN_READ,
                              ("Kept the previous model: could not reload \"%s\".", path.c_str()), ("%s", e.what()));
        }
      }
    }
    lock.lock();
  }
}

void stopWatcher(DttMatchImpl* impl) {
  if (!impl->watcher) return;
  {
    std::lock_guard<std::mutex> lock(impl->watcher->mutex);
    impl->watcher->quit = true;
  }
  impl->watcher->wake.notify_all();
  impl->watcher->thread.join();
  impl->watcher.reset();
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstDttMatch* self = DTT_MATCH(object);
  DttMatchImpl* impl = self->impl;
  dttGuardVoid(object, [&]() {
    if (id == PROP_MODEL) {
      const char* s = g_value_get_string(value);
      const std::string path = s ? s : "";
      GST_OBJECT_LOCK(object);
      const bool started = impl->started;
      if (!started) impl->model_path = path;
      GST_OBJECT_UNLOCK(object);
      if (started) swapModel(self, path);
      return;
    }
    GST_OBJECT_LOCK(object);
    switch (id) {
      case PROP_THRESHOLD: impl->threshold = g_value_get_float(value); break;
      case PROP_COLOR_CHECK: impl->color_check = g_value_get_float(value); break;
      case PROP_MAX_DETECTIONS: impl->max_detections = g_value_get_int(value); break;
      case PROP_INTERVAL: impl->interval = g_value_get_uint(value); break;
      case PROP_THREADS: impl->threads = g_value_get_int(value); break;
      case PROP_METHOD: impl->method = static_cast<dtt::MatchMethod>(g_value_get_enum(value)); break;
      case PROP_SEARCH: impl->search = static_cast<dtt::SearchMode>(g_value_get_enum(value)); break;
      case PROP_RANK_CONFIDENCE: impl->rank_confidence = g_value_get_float(value); break;
      case PROP_CALIBRATED: impl->calibrated = g_value_get_boolean(value); break;
      case PROP_CASCADE_BEST: impl->cascade_best = g_value_get_int(value); break;
      case PROP_REFINE: impl->refine.mode = static_cast<dtt::RefineMode>(g_value_get_enum(value)); break;
      case PROP_MIN_FIT: impl->refine.min_fit = g_value_get_float(value); break;
      case PROP_CONTOUR: impl->contour = g_value_get_boolean(value); break;
      case PROP_WATCH_MODEL: impl->watch = g_value_get_boolean(value); break;
      case PROP_WATCH_INTERVAL: impl->watch_interval_ms = g_value_get_uint(value); break;
      case PROP_OBJECTS: {
        const char* s = g_value_get_string(value);
        const std::string names = s ? s : "";
        std::vector<int> ids;
        std::string err;
        if (impl->loaded.model && !impl->loaded.model->objectIds(names, ids, err)) {
          GST_OBJECT_UNLOCK(object);
          GST_ELEMENT_WARNING(object, RESOURCE, SETTINGS, ("Ignored objects=\"%s\".", names.c_str()),
                              ("%s", err.c_str()));
          return;
        }
        impl->objects = names;
        impl->object_ids = ids;
        break;
      }
      default:
        G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
        break;
    }
    GST_OBJECT_UNLOCK(object);
  });
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttMatchImpl* impl = DTT_MATCH(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_MODEL: g_value_set_string(value, impl->model_path.empty() ? nullptr : impl->model_path.c_str()); break;
    case PROP_THRESHOLD: g_value_set_float(value, impl->threshold); break;
    case PROP_COLOR_CHECK: g_value_set_float(value, impl->color_check); break;
    case PROP_MAX_DETECTIONS: g_value_set_int(value, impl->max_detections); break;
    case PROP_INTERVAL: g_value_set_uint(value, impl->interval); break;
    case PROP_THREADS: g_value_set_int(value, impl->threads); break;
    case PROP_METHOD: g_value_set_enum(value, static_cast<gint>(impl->method)); break;
    case PROP_SEARCH: g_value_set_enum(value, static_cast<gint>(impl->search)); break;
    case PROP_RANK_CONFIDENCE: g_value_set_float(value, impl->rank_confidence); break;
    case PROP_CALIBRATED: g_value_set_boolean(value, impl->calibrated); break;
    case PROP_CASCADE_BEST: g_value_set_int(value, impl->cascade_best); break;
    case PROP_REFINE: g_value_set_enum(value, static_cast<gint>(impl->refine.mode)); break;
    case PROP_MIN_FIT: g_value_set_float(value, impl->refine.min_fit); break;
    case PROP_CONTOUR: g_value_set_boolean(value, impl->contour); break;
    case PROP_WATCH_MODEL: g_value_set_boolean(value, impl->watch); break;
    case PROP_WATCH_INTERVAL: g_value_set_uint(value, impl->watch_interval_ms); break;
    case PROP_RELOAD_FAILURES: g_value_set_uint64(value, impl->reload_failures.load()); break;
    case PROP_OBJECTS: g_value_set_string(value, impl->objects.c_str()); break;
    case PROP_OWN_PYRAMIDS: g_value_set_uint64(value, impl->own_pyramids.load()); break;
    case PROP_SHARED_PYRAMIDS: g_value_set_uint64(value, impl->shared_pyramids.load()); break;
    case PROP_SWAPS: g_value_set_uint64(value, impl->swaps.load()); break;
    case PROP_OBJECTS_MATCHED: g_value_set_uint64(value, impl->objects_matched.load()); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

// The model is loaded here, at READY->PAUSED, so a missing or corrupt file fails the state
// change with an error naming it, never mid-stream.
gboolean start(GstBaseTransform* trans) {
  GstDttMatch* self = DTT_MATCH(trans);
  DttMatchImpl* impl = self->impl;
  return dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
    GST_OBJECT_LOCK(trans);
    const std::string path = impl->model_path, names = impl->objects;
    GST_OBJECT_UNLOCK(trans);
    if (path.empty()) {
      GST_ELEMENT_ERROR(trans, RESOURCE, NOT_FOUND, ("No model file given."), ("set the \"model\" property"));
      return FALSE;
    }
    GST_OBJECT_LOCK(trans);
    const bool watch = impl->watch;
    GST_OBJECT_UNLOCK(trans);
    Loaded l;
    std::vector<int> ids;
    const FileVersion version = versionOf(path);
    if (watch && !version.exists) {
      // Learning into it has not saved yet: frames pass without detections until it appears.
      GST_INFO_OBJECT(trans, "watching %s, which does not exist yet", path.c_str());
    } else {
      try {
        l = load(path);
      } catch (const std::exception& e) {
        GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_READ, ("Could not load model \"%s\".", path.c_str()), ("%s", e.what()));
        return FALSE;
      }
      std::string err;
      if (!l.model->objectIds(names, ids, err)) {
        GST_ELEMENT_ERROR(trans, RESOURCE, SETTINGS, ("Model \"%s\" does not fit objects=\"%s\".", path.c_str(),
                                                      names.c_str()), ("%s", err.c_str()));
        return FALSE;
      }
    }
    GST_OBJECT_LOCK(trans);
    impl->loaded = std::move(l);
    impl->object_ids = ids;
    impl->started = true;
    GST_OBJECT_UNLOCK(trans);
    impl->reload_failures = 0;
    if (watch) {
      impl->watcher = std::make_unique<ModelWatcher>();
      impl->watcher->thread = std::thread(watchLoop, self, version);
    }
    impl->frame = 0;
    impl->warned_own_maps = false;
    impl->warned_no_color = false;
    impl->own_pyramids = 0;
    impl->shared_pyramids = 0;
    return TRUE;
  });
}

gboolean stop(GstBaseTransform* trans) {
  DttMatchImpl* impl = DTT_MATCH(trans)->impl;
  stopWatcher(impl);
  GST_OBJECT_LOCK(trans);
  impl->started = false;
  impl->loaded = Loaded();
  GST_OBJECT_UNLOCK(trans);
  return TRUE;
}

// The buffer's rankings (dtt/gst/ranking_meta.h), in the engine's terms.
std::vector<dtt::RegionRanking> bufferRankings(GstBuffer* buf) {
  std::vector<dtt::RegionRanking> out;
  const guint count = dtt_buffer_get_ranking_count(buf);
  for (guint r = 0; r < count; ++r) {
    GstVideoRectangle rect{0, 0, 0, 0};
    gboolean frame = FALSE;
    const guint n = dtt_buffer_get_ranking(buf, r, &rect, &frame, nullptr, nullptr, 0);
    std::vector<const gchar*> names(n);
    std::vector<gdouble> scores(n);
    dtt_buffer_get_ranking(buf, r, &rect, &frame, names.data(), scores.data(), n);
    dtt::RegionRanking rk;
    if (!frame) rk.box = cv::Rect2d(rect.x, rect.y, rect.w, rect.h);
    for (guint i = 0; i < n; ++i) rk.objects.push_back({names[i], static_cast<float>(scores[i])});
    out.push_back(std::move(rk));
  }
  return out;
}

GstFlowReturn transformIp(GstBaseTransform* trans, GstBuffer* buf) {
  GstDttMatch* self = DTT_MATCH(trans);
  DttMatchImpl* impl = self->impl;
  GstVideoFilter* filter = GST_VIDEO_FILTER(trans);
  return dttGuard(GST_ELEMENT(trans), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(trans);
    const Loaded l = impl->loaded;
    dtt::MatchOptions opt;
    opt.threshold = impl->threshold;
    opt.color_check = impl->color_check;
    opt.max_detections = impl->max_detections;
    opt.threads = impl->threads;
    opt.method = impl->method;
    opt.search = impl->search;
    opt.rank_confidence = impl->rank_confidence;
    opt.calibrated = impl->calibrated;
    opt.cascade_best = impl->cascade_best;
    opt.objects = impl->object_ids;
    const dtt::RefineOptions refine = impl->refine;
    const bool contour = impl->contour;
    const guint interval = impl->interval;
    GST_OBJECT_UNLOCK(trans);
    const guint64 frame = impl->frame++;
    if (!l.matcher || (interval > 1 && frame % interval != 0)) return GST_FLOW_OK;

    const int w = GST_VIDEO_INFO_WIDTH(&filter->in_info), h = GST_VIDEO_INFO_HEIGHT(&filter->in_info);
    const std::vector<dtt::RegionRanking> rankings =
        opt.search == dtt::SearchMode::All ? std::vector<dtt::RegionRanking>() : bufferRankings(buf);
    const bool color = opt.color_check > 0;
    auto noColor = [&]() {
      if (!impl->warned_no_color) {
        impl->warned_no_color = true;
        GST_ELEMENT_WARNING(trans, STREAM, FORMAT, ("color-check is set but %dx%d %s frames carry no usable colour: "
                            "matching without the check.", w, h,
                            gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&filter->in_info))), (nullptr));
      }
      opt.color_check = 0;
    };
    dtt::MatchTimings timings;
    std::vector<dtt::Match> matches;
    if (auto attached = dttAttachedPyramid(buf, &filter->in_info, l.model->params, color)) {
      ++impl->shared_pyramids;
      if (color && attached->color_map.empty()) noColor();
      matches = dtt::matchRanked(*l.matcher, *attached, opt, rankings, &timings);
    } else {
      // No dttgradient meta: the maps built here cover only what each search reads (the parts
      // of the frame around ranked regions, or all of it).
      ++impl->own_pyramids;
      if (!impl->warned_own_maps &&
          dtt::rankedSearchArea(*l.matcher, cv::Size(w, h), opt, rankings).size() == cv::Size(w, h)) {
        impl->warned_own_maps = true;
        GST_WARNING_OBJECT(trans, "no dttgradient meta with the model's parameters (spreading %s): computing the "
                           "maps here", l.model->params.spreadingText().c_str());
      }
      DttMappedFrame mapped(&filter->in_info, buf, GST_MAP_READ);
      if (!mapped.ok()) {
        GST_ELEMENT_ERROR(trans, STREAM, FAILED, ("Could not map the frame for reading."), (nullptr));
        return GST_FLOW_ERROR;
      }
      const cv::Mat bgr = color ? dttColorImage(mapped.frame()) : cv::Mat();
      if (color && bgr.empty()) noColor();
      if (!impl->builder || !impl->builder->params().sameMaps(l.model->params))
        impl->builder = std::make_unique<dtt::PyramidBuilder>(l.model->params);
      matches = dtt::matchRanked(*l.matcher, dtt::buildingSource(*impl->builder, dttAnalysisImage(mapped.frame()), bgr),
                                 cv::Size(w, h), opt, rankings, &timings);
    }
    impl->objects_matched += static_cast<guint64>(timings.objects_tried);
    if (refine.mode != dtt::RefineMode::None && !matches.empty()) {
      // Refinement reads the frame's own pixels (the pyramid keeps only quantized maps).
      DttMappedFrame mapped(&filter->in_info, buf, GST_MAP_READ);
      if (!mapped.ok()) {
        GST_ELEMENT_ERROR(trans, STREAM, FAILED, ("Could not map the frame for reading."), (nullptr));
        return GST_FLOW_ERROR;
      }
      matches = dtt::refineMatches(dttAnalysisImage(mapped.frame()), *l.model, matches, refine);
    }
    GST_LOG_OBJECT(trans, "frame %" G_GUINT64_FORMAT ": %zu detections", frame, matches.size());
    if (dttPeerTakesRawMatches(GST_BASE_TRANSFORM_SRC_PAD(trans)))  // a dttnms right after: one meta
      dttRawMatchesMeta().attach(buf, std::make_shared<const DttRawMatches>(DttRawMatches{
                                          l.model, std::move(matches), static_cast<guint>(w), static_cast<guint>(h),
                                          contour}));
    else
      dtt::gst::attachMatches(buf, *l.model, matches, static_cast<guint>(w), static_cast<guint>(h), nullptr, contour);
    return GST_FLOW_OK;
  });
}

gboolean setInfo(GstVideoFilter*, GstCaps*, GstVideoInfo*, GstCaps*, GstVideoInfo*) { return TRUE; }

void finalize(GObject* object) {
  stopWatcher(DTT_MATCH(object)->impl);
  delete DTT_MATCH(object)->impl;
  G_OBJECT_CLASS(gst_dtt_match_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_match_class_init(GstDttMatchClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_match_debug, "dttmatch", 0, "dtt template matching");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  g_object_class_install_property(gobject, PROP_MODEL,
      g_param_spec_string("model", "Model",
                          "Model file (dtt-train output). Loaded at READY->PAUSED; setting it while PLAYING loads the "
                          "new file in the caller's thread and swaps it in without dropping frames",
                          nullptr, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_THRESHOLD,
      g_param_spec_float("threshold", "Threshold", "Minimum score of a detection, in percent (full resolution)", 0.0f,
                         100.0f, dtt::defaults::kThreshold, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_COLOR_CHECK,
      g_param_spec_float("color-check", "Colour check",
                         "Drop candidates whose colours agree with the template's colour samples at fewer than this "
                         "fraction of them (0 = off; needs colour frames and a model learnt from colour images or "
                         "meshes)",
                         0.0f, 1.0f, dtt::defaults::kColorCheck, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MAX_DETECTIONS,
      g_param_spec_int("max-detections", "Max detections",
                       "Attach only the best N raw matches per frame, before any NMS (0 = all); to cap the "
                       "detections after NMS use dttnms max-detections",
                       0, G_MAXINT, 0, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_INTERVAL,
      g_param_spec_uint("interval", "Interval",
                        "Match every Nth frame; the frames in between pass without detections", 1, G_MAXUINT, 1,
                        DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_THREADS,
      g_param_spec_int("threads", "Threads", "Matcher worker threads", 1, 256, dtt::defaults::kThreads,
                       DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_METHOD,
      g_param_spec_enum("method", "Method",
                        "How templates are searched: auto runs the model's DTT-OPT cascades (dtt-train --method "
                        "dtt-opt or --upgrade) where it has them; exhaustive matches every template everywhere",
                        matchMethodType(), static_cast<gint>(dtt::MatchMethod::Auto), DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_SEARCH,
      g_param_spec_enum("search", "Search",
                        "all: every object's detections; first-match: try the objects one after the other and stop "
                        "at the first that has a detection above the threshold, in the order of the buffer's "
                        "ranking meta (dtt/gst/ranking_meta.h, dttrank) when it has one, else of the objects "
                        "property; with rankings of regions, each region on its own; ranked: in each ranked "
                        "region only the objects its ranking lists (all objects when the buffer has no ranking)",
                        searchModeType(), static_cast<gint>(dtt::SearchMode::All), DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_RANK_CONFIDENCE,
      g_param_spec_float("rank-confidence", "Rank confidence",
                         "search=first-match after a ranking: a detection ends the search only once the objects "
                         "tried hold this share of the ranking's scores (or every ranked object was tried); the "
                         "detections of every object tried are kept. 0 = stop at the first object with a "
                         "detection", 0.0f, 1.0f, dtt::defaults::kRankConfidence, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_CALIBRATED,
      g_param_spec_boolean("calibrated", "Calibrated",
                           "Use the model's calibrated scores (dtt-train --method dtt-opt or --upgrade) where it has "
                           "them: the threshold applies to them and detections carry them",
                           TRUE, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_CASCADE_BEST,
      g_param_spec_int("cascade-best", "Cascade best",
                       "method=auto: per window that passes a DTT-OPT cascade, only this many of the cluster's "
                       "templates that score best there go on to the finer levels (fewer detections, faster at "
                       "many templates); 0 = every template near a passing window",
                       0, 64, dtt::defaults::kCascadeBest, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_REFINE,
      g_param_spec_enum("refine", "Refine",
                        "Sub-pixel, sub-degree position, angle and scale of parts learnt from images: duplicates of a "
                        "part (rotated boxes overlapping by IoU > 0.5) are dropped first, so each part is refined "
                        "once; refined matches that find fewer than min-fit of their edges are dropped",
                        refineModeType(), static_cast<gint>(dtt::RefineMode::None), DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_MIN_FIT,
      g_param_spec_float("min-fit", "Minimum fit",
                         "With refine: the fraction of a part's edge points that must find the frame's edges within "
                         "a pixel (0 = keep every match, refined or not)",
                         0.0f, 1.0f, dtt::RefineOptions().min_fit, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_CONTOUR,
      g_param_spec_boolean("contour", "Contour",
                           "Attach each detection's contour (the part's outline at its pose, or the template's "
                           "feature points) to its ROI's \"dtt\" structure",
                           FALSE, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_WATCH_MODEL,
      g_param_spec_boolean("watch-model", "Watch model",
                           "Reload the model file whenever it changes (e.g. while dttlearn learns into it): read in a "
                           "thread of its own and swapped in between frames, so no frame waits or is dropped; a file "
                           "that fails to load keeps the previous model and posts a warning",
                           FALSE, DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_WATCH_INTERVAL,
      g_param_spec_uint("watch-interval", "Watch interval", "With watch-model: how often the file is checked, in ms",
                        10, 60000, 500, DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_RELOAD_FAILURES,
      g_param_spec_uint64("reload-failures", "Reload failures",
                          "Model files (new versions, or model property changes) that failed to load while running",
                          0, G_MAXUINT64, 0, DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_OBJECTS,
      g_param_spec_string("objects", "Objects", "Comma-separated object names to look for (empty = all)", "",
                          DTT_PARAM_PLAYING));
  g_object_class_install_property(gobject, PROP_OWN_PYRAMIDS,
      g_param_spec_uint64("pyramids-computed", "Pyramids computed",
                          "Frames for which no fitting dttgradient meta was found and the maps were computed here", 0,
                          G_MAXUINT64, 0, DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_SHARED_PYRAMIDS,
      g_param_spec_uint64("pyramids-shared", "Pyramids shared", "Frames matched on a dttgradient meta", 0, G_MAXUINT64,
                          0, DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_OBJECTS_MATCHED,
      g_param_spec_uint64("objects-matched", "Objects matched",
                          "Objects matched so far, summed over the frames (first-match stops early)", 0, G_MAXUINT64, 0,
                          DTT_PARAM_STATS));
  g_object_class_install_property(gobject, PROP_SWAPS,
      g_param_spec_uint64("model-swaps", "Model swaps", "Models swapped in while running", 0, G_MAXUINT64, 0,
                          DTT_PARAM_STATS));

  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_ANALYSIS_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT template matcher", "Filter/Analyzer/Video",
      "Finds the objects of a dtt model in each frame and attaches a GstVideoRegionOfInterestMeta per detection. "
      "Example: gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch "
      "model=part.dtt ! dttnms ! dttjson location=- ! fakesink",
      "gst-dtt developers");
  trans->start = start;
  trans->stop = stop;
  trans->transform_ip = transformIp;
  GST_VIDEO_FILTER_CLASS(klass)->set_info = setInfo;
  gst_type_mark_as_plugin_api(refineModeType(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(searchModeType(), static_cast<GstPluginAPIFlags>(0));
}

static void gst_dtt_match_init(GstDttMatch* self) {
  self->impl = new DttMatchImpl();
}
