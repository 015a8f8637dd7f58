/**
 * SECTION:element-dttlearn
 * @title: dttlearn
 *
 * Learns an object from a live stream or a clip while it plays (the DTT paper's online
 * learning): each frame's view of the object becomes a template, kept only when it differs by
 * at least min-difference percent from every template the object already has. Where the object
 * is comes from region-source: a ROI meta (an application's, or dttmatch's while it tracks the
 * object), a fixed rect, a regions file (one line a frame: x,y,w,h or VOT's 8-number polygon),
 * or auto (the object on a uniform background). The model is saved atomically every save-every
 * new templates, and at EOS; its other objects are kept. A dttmatch with watch-model=true on the
 * same file detects the object while it is being learnt. Frames pass unchanged; each one carries
 * what was learnt for dttoverlay to draw, and every template learnt posts a "dttlearn-template"
 * element message.
 *
 * Learning runs in the streaming thread (a few milliseconds a frame with line2d). To keep a live
 * source at its rate whatever the learning costs, put it on a branch of its own behind a leaky
 * queue: tee ! queue leaky=downstream max-size-buffers=1 ! dttlearn.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 v4l2src ! videoconvert ! dttlearn object=mug model=mug.dtt region-source=rect rect=200,120,240,240 ! dttoverlay ! videoconvert ! autovideosink
 * ]|
 */
#include "elements.hpp"
#include "learn_meta.hpp"
#include "serial_worker.hpp"
#include "video_mat.hpp"

#include "dtt/learn/calibration.hpp"
#include "dtt/learn/dtt_opt.hpp"
#include "dtt/learn/negatives.hpp"
#include "dtt/online.hpp"
#include "dtt/regions.hpp"

#include <gst/video/gstvideofilter.h>
#include <gst/video/gstvideometa.h>
#include <opencv2/imgproc.hpp>

#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <sstream>

GST_DEBUG_CATEGORY_STATIC(dtt_learn_debug);
#define GST_CAT_DEFAULT dtt_learn_debug

namespace {

enum class LearnMethod { Line2d = 0, Dtt = 1 };
enum class RegionSource { Roi = 0, Rect = 1, File = 2, Auto = 3 };

struct Settings {
  std::string object, model_path, regions_path, roi_type, negatives;
  LearnMethod method = LearnMethod::Line2d;
  RegionSource source = RegionSource::Roi;
  float min_difference = 6.0f;
  bool learning = true;
  int max_templates = 1000;
  guint save_every = 10;
  guint64 learn_frames = 0;  // 0 = every frame
  int features = 63;
  bool replace = false;
  bool cascades = false;
  bool have_rect = false;
  cv::Rect rect;
};

}  // namespace

struct DttLearnImpl {
  Settings settings;  // under the object lock
  bool started = false;

  // Set up at start(), torn down at stop().
  std::mutex model_mutex;  // the learner, between the streaming thread and the worker
  std::unique_ptr<dtt::OnlineLearner> learner;
  std::shared_ptr<dtt::learn::NegativePool> pool;  // method=dtt or cascades
  std::vector<dtt::Region> regions;

  // What saves and rebuilds need, under control_mutex: the streaming thread, the application's
  // (learning=false, the rebuild-cascades action) and the state changes all post to the worker.
  // Worker jobs never take it, so it may be held while waiting for them.
  std::mutex control_mutex;
  std::unique_ptr<DttSerialWorker> worker;
  bool rebuild_cascades = false;
  int unsaved = 0;                // templates learnt since the last save was posted
  bool cascades_current = true;   // nothing learnt since the last rebuild

  // Streaming thread.
  guint64 frame = 0;
  bool warned_no_region = false;

  // Statistics.
  std::atomic<int> templates{0};
  std::atomic<guint64> learnt{0}, frames_learning{0}, saves{0};
  std::atomic<double> learn_ms{0};
};

struct GstDttLearn {
  GstVideoFilter parent;
  DttLearnImpl* impl;
};
struct GstDttLearnClass {
  GstVideoFilterClass parent_class;
  void (*rebuild_cascades)(GstDttLearn* self);
};

G_DEFINE_TYPE(GstDttLearn, gst_dtt_learn, GST_TYPE_VIDEO_FILTER)
#define DTT_LEARN(o) (reinterpret_cast<GstDttLearn*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttlearn, "dttlearn", GST_RANK_NONE, gst_dtt_learn_get_type())

enum {
  PROP_0, PROP_OBJECT, PROP_MODEL, PROP_MIN_DIFFERENCE, PROP_METHOD, PROP_LEARNING, PROP_MAX_TEMPLATES,
  PROP_REGION_SOURCE, PROP_RECT, PROP_REGIONS, PROP_ROI_TYPE, PROP_SAVE_EVERY, PROP_FEATURES, PROP_REPLACE,
  PROP_CASCADES, PROP_NEGATIVES, PROP_LEARN_FRAMES, PROP_TEMPLATES, PROP_LEARNT, PROP_SAVES, PROP_LEARN_MS
};
enum { SIGNAL_REBUILD_CASCADES, N_SIGNALS };
static guint learn_signals[N_SIGNALS];

namespace {

GType learnMethodType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(LearnMethod::Line2d), "LINE-2D: the strongest gradient features, spread over the object",
       "line2d"},
      {static_cast<gint>(LearnMethod::Dtt),
       "DTT: twice the features, of which a linear SVM against clutter keeps the most telling (needs the negative "
       "pool)",
       "dtt"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttLearnMethod", values));
  return type;
}

GType regionSourceType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(RegionSource::Roi),
       "A GstVideoRegionOfInterestMeta: the one of type roi-type (default: the object's name), else the frame's only "
       "ROI",
       "roi"},
      {static_cast<gint>(RegionSource::Rect), "The fixed rectangle of the rect property", "rect"},
      {static_cast<gint>(RegionSource::File),
       "The regions file of the regions property: line N is the Nth frame, x,y,w,h or a polygon", "file"},
      {static_cast<gint>(RegionSource::Auto), "The object segmented from a uniform background", "auto"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttLearnRegionSource", values));
  return type;
}

void postSaved(GstDttLearn* self, const std::string& path, const dtt::Model& m, int templates) {
  GstStructure* s = gst_structure_new("dttlearn-saved", "location", G_TYPE_STRING, path.c_str(), "templates",
                                      G_TYPE_INT, templates, "objects", G_TYPE_INT, static_cast<int>(m.objects.size()),
                                      "model-templates", G_TYPE_INT, static_cast<int>(m.templates.size()), nullptr);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

// Writes the learner's model as it is now (in the worker thread), atomically, so readers see the
// old file or the new one.
void saveSnapshot(GstDttLearn* self) {
  DttLearnImpl* impl = self->impl;
  std::shared_ptr<const dtt::Model> snapshot;
  int templates = 0;
  {
    std::lock_guard<std::mutex> lock(impl->model_mutex);
    if (!impl->learner) return;
    snapshot = std::make_shared<const dtt::Model>(impl->learner->model());
    templates = impl->learner->templates();
  }
  GST_OBJECT_LOCK(self);
  const std::string path = impl->settings.model_path;
  GST_OBJECT_UNLOCK(self);
  try {
    dtt::saveModel(*snapshot, path);
    ++impl->saves;
    GST_INFO_OBJECT(self, "saved %s: %d templates of the object, %zu in all", path.c_str(), templates,
                    snapshot->templates.size());
    postSaved(self, path, *snapshot, templates);
  } catch (const std::exception& e) {
    GST_ELEMENT_WARNING(self, RESOURCE, WRITE, ("Could not save the model \"%s\"; learning goes on.", path.c_str()),
                        ("%s", e.what()));
  }
}

// Saves in the worker: the streaming thread goes on at once. Saves queue behind each other and
// behind a cascade rebuild; each writes the model as it is when it runs. control_mutex held.
void postSave(GstDttLearn* self) {
  if (!self->impl->worker) return;
  self->impl->unsaved = 0;
  self->impl->worker->post([self]() { saveSnapshot(self); });
}

// The object's cascades (DTT-OPT) and the model's calibration, rebuilt in the worker on a
// snapshot and put back into the learner's model (templates are only ever appended, so the
// snapshot's ids stay valid), then saved. control_mutex held.
void postRebuild(GstDttLearn* self) {
  DttLearnImpl* impl = self->impl;
  if (!impl->worker || !impl->rebuild_cascades || !impl->pool) return;
  auto snapshot = std::make_shared<dtt::Model>();
  std::vector<dtt::learn::PositiveView> views;
  int object_id = -1;
  {
    std::lock_guard<std::mutex> lock(impl->model_mutex);
    if (!impl->learner) return;
    *snapshot = impl->learner->model();
    views = impl->learner->views();
    object_id = impl->learner->objectId();
  }
  impl->cascades_current = true;
  std::shared_ptr<const dtt::learn::NegativePool> pool = impl->pool;
  impl->worker->post([self, snapshot, views, object_id, pool]() {
    DttLearnImpl* impl = self->impl;
    try {
      const auto t0 = std::chrono::steady_clock::now();
      dtt::learn::CascadeStats st;
      auto cascades = dtt::learn::buildCascades(*snapshot, object_id, views, *pool, dtt::learn::DttOptOptions(), &st);
      dtt::learn::setCascades(*snapshot, object_id, cascades);
      dtt::learn::calibrateScores(*snapshot, *pool);  // what dtt-train --method dtt-opt does too
      {
        std::lock_guard<std::mutex> lock(impl->model_mutex);
        if (!impl->learner) return;
        dtt::Model& m = impl->learner->editModel();
        dtt::learn::setCascades(m, object_id, std::move(cascades));
        // Calibration of the templates the snapshot had; later ones keep the identity.
        m.calibration.resize(m.templates.size());
        std::copy(snapshot->calibration.begin(), snapshot->calibration.end(), m.calibration.begin());
      }
      GST_INFO_OBJECT(self, "cascades rebuilt: %d templates in %d clusters, %.1f s", st.templates, st.clusters,
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    } catch (const std::exception& e) {
      GST_ELEMENT_WARNING(self, LIBRARY, FAILED, ("Could not rebuild the cascades; the model keeps its old ones."),
                          ("%s", e.what()));
    }
    saveSnapshot(self);
  });
  impl->unsaved = 0;
}

// Learning stopped (learning=false, learn-frames gone by, EOS, stop): rebuild the cascades if
// anything was learnt since the last rebuild, else save what is unsaved. control_mutex held.
void learningStopped(GstDttLearn* self) {
  DttLearnImpl* impl = self->impl;
  if (impl->rebuild_cascades && !impl->cascades_current) postRebuild(self);
  else if (impl->unsaved > 0) postSave(self);
}

void rebuildCascadesAction(GstDttLearn* self) {
  dttGuardVoid(G_OBJECT(self), [&]() {
    GST_OBJECT_LOCK(self);
    const bool started = self->impl->started;
    GST_OBJECT_UNLOCK(self);
    if (!started) {
      GST_WARNING_OBJECT(self, "rebuild-cascades: not running");
      return;
    }
    std::lock_guard<std::mutex> lock(self->impl->control_mutex);
    postRebuild(self);
  });
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstDttLearn* self = DTT_LEARN(object);
  DttLearnImpl* impl = self->impl;
  dttGuardVoid(object, [&]() {
    auto str = [&]() { const char* s = g_value_get_string(value); return std::string(s ? s : ""); };
    bool stopped_learning = false;
    GST_OBJECT_LOCK(object);
    Settings& s = impl->settings;
    switch (id) {
      case PROP_OBJECT: s.object = str(); break;
      case PROP_MODEL: s.model_path = str(); break;
      case PROP_REGIONS: s.regions_path = str(); break;
      case PROP_ROI_TYPE: s.roi_type = str(); break;
      case PROP_NEGATIVES: s.negatives = str(); break;
      case PROP_MIN_DIFFERENCE: s.min_difference = g_value_get_float(value); break;
      case PROP_METHOD: s.method = static_cast<LearnMethod>(g_value_get_enum(value)); break;
      case PROP_LEARNING:
        stopped_learning = impl->started && s.learning && !g_value_get_boolean(value);
        s.learning = g_value_get_boolean(value);
        break;
      case PROP_MAX_TEMPLATES: s.max_templates = g_value_get_int(value); break;
      case PROP_REGION_SOURCE: s.source = static_cast<RegionSource>(g_value_get_enum(value)); break;
      case PROP_SAVE_EVERY: s.save_every = g_value_get_uint(value); break;
      case PROP_LEARN_FRAMES: s.learn_frames = g_value_get_uint64(value); break;
      case PROP_FEATURES: s.features = g_value_get_int(value); break;
      case PROP_REPLACE: s.replace = g_value_get_boolean(value); break;
      case PROP_CASCADES: s.cascades = g_value_get_boolean(value); break;
      case PROP_RECT: {
        const std::string text = str();
        cv::Rect r;
        if (text.empty()) {
          s.have_rect = false;
        } else if (dtt::parseRect(text, r)) {
          s.rect = r;
          s.have_rect = true;
        } else {
          GST_OBJECT_UNLOCK(object);
          GST_ELEMENT_WARNING(object, RESOURCE, SETTINGS, ("Ignored rect=\"%s\".", text.c_str()),
                              ("expected x,y,w,h with x, y >= 0 and w, h > 0"));
          return;
        }
        break;
      }
      default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
    }
    GST_OBJECT_UNLOCK(object);
    // Learning stopped: the moment to rebuild the cascades and to save what was learnt.
    if (stopped_learning) {
      std::lock_guard<std::mutex> lock(impl->control_mutex);
      learningStopped(self);
    }
  });
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttLearnImpl* impl = DTT_LEARN(object)->impl;
  GST_OBJECT_LOCK(object);
  const Settings& s = impl->settings;
  auto setStr = [&](const std::string& v) { g_value_set_string(value, v.empty() ? nullptr : v.c_str()); };
  switch (id) {
    case PROP_OBJECT: setStr(s.object); break;
    case PROP_MODEL: setStr(s.model_path); break;
    case PROP_REGIONS: setStr(s.regions_path); break;
    case PROP_ROI_TYPE: setStr(s.roi_type); break;
    case PROP_NEGATIVES: setStr(s.negatives); break;
    case PROP_MIN_DIFFERENCE: g_value_set_float(value, s.min_difference); break;
    case PROP_METHOD: g_value_set_enum(value, static_cast<gint>(s.method)); break;
    case PROP_LEARNING: g_value_set_boolean(value, s.learning); break;
    case PROP_MAX_TEMPLATES: g_value_set_int(value, s.max_templates); break;
    case PROP_REGION_SOURCE: g_value_set_enum(value, static_cast<gint>(s.source)); break;
    case PROP_SAVE_EVERY: g_value_set_uint(value, s.save_every); break;
    case PROP_LEARN_FRAMES: g_value_set_uint64(value, s.learn_frames); break;
    case PROP_FEATURES: g_value_set_int(value, s.features); break;
    case PROP_REPLACE: g_value_set_boolean(value, s.replace); break;
    case PROP_CASCADES: g_value_set_boolean(value, s.cascades); break;
    case PROP_RECT: {
      char b[64] = "";
      if (s.have_rect) std::snprintf(b, sizeof b, "%d,%d,%d,%d", s.rect.x, s.rect.y, s.rect.width, s.rect.height);
      g_value_set_string(value, s.have_rect ? b : nullptr);
      break;
    }
    case PROP_TEMPLATES: g_value_set_int(value, impl->templates.load()); break;
    case PROP_LEARNT: g_value_set_uint64(value, impl->learnt.load()); break;
    case PROP_SAVES: g_value_set_uint64(value, impl->saves.load()); break;
    case PROP_LEARN_MS: {
      const guint64 n = impl->frames_learning.load();
      g_value_set_double(value, n ? impl->learn_ms.load() / n : 0.0);
      break;
    }
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

bool fileExists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ','))
    if (!part.empty()) out.push_back(part);
  return out;
}

// Everything that can fail is checked here, at READY->PAUSED, so a bad setting fails the state
// change with an error naming it, never mid-stream. An existing model file that cannot be read
// is an error too: writing over it would lose its objects.
gboolean start(GstBaseTransform* trans) {
  GstDttLearn* self = DTT_LEARN(trans);
  DttLearnImpl* impl = self->impl;
  return dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
    GST_OBJECT_LOCK(trans);
    const Settings s = impl->settings;
    GST_OBJECT_UNLOCK(trans);
    if (s.object.empty()) {
      GST_ELEMENT_ERROR(trans, RESOURCE, SETTINGS, ("No object name given."), ("set the \"object\" property"));
      return FALSE;
    }
    if (s.model_path.empty()) {
      GST_ELEMENT_ERROR(trans, RESOURCE, NOT_FOUND, ("No model file given."), ("set the \"model\" property"));
      return FALSE;
    }
    if (s.source == RegionSource::Rect && !s.have_rect) {
      GST_ELEMENT_ERROR(trans, RESOURCE, SETTINGS, ("region-source=rect needs the rect property (x,y,w,h)."),
                        (nullptr));
      return FALSE;
    }
    std::vector<dtt::Region> regions;
    if (s.source == RegionSource::File) {
      if (s.regions_path.empty()) {
        GST_ELEMENT_ERROR(trans, RESOURCE, NOT_FOUND, ("region-source=file needs the regions property."), (nullptr));
        return FALSE;
      }
      try {
        regions = dtt::loadRegions(s.regions_path);
      } catch (const std::exception& e) {
        GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_READ, ("Could not read regions file \"%s\".", s.regions_path.c_str()),
                          ("%s", e.what()));
        return FALSE;
      }
    }
    dtt::Model model;
    bool replaced = false;
    if (fileExists(s.model_path)) {
      try {
        model = dtt::loadModel(s.model_path);
      } catch (const std::exception& e) {
        GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_READ,
                          ("Model \"%s\" exists but cannot be read; refusing to write over it.", s.model_path.c_str()),
                          ("%s", e.what()));
        return FALSE;
      }
      const int existing = model.findObject(s.object);
      if (existing >= 0 && s.replace) replaced = dtt::removeObjectTemplates(model, existing) > 0;
    }
    const int existing = model.findObject(s.object);
    const bool had_cascades =
        existing >= 0 && std::any_of(model.cascades.begin(), model.cascades.end(),
                                     [&](const dtt::Cascade& c) { return c.object_id == existing; });
    const bool rebuild = s.cascades || had_cascades;
    std::shared_ptr<dtt::learn::NegativePool> pool;
    if (s.method == LearnMethod::Dtt || rebuild) {
      std::vector<std::string> sources = splitList(s.negatives);
      if (sources.empty()) sources.push_back(dtt::learn::defaultNegativeFolder());
      try {
        std::string note;
        const auto t0 = std::chrono::steady_clock::now();
        pool = std::make_shared<dtt::learn::NegativePool>(dtt::learn::cachedNegativePool(
            sources, model.params, dtt::learn::NegativeOptions(), dtt::learn::defaultCacheFolder(), nullptr, &note));
        GST_INFO_OBJECT(trans, "negative pool: %zu images, %zu windows (%s), %.1f s", pool->images(),
                        pool->windows.size(), note.c_str(),
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      } catch (const std::exception& e) {
        GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_READ, ("Could not get the negative pool that %s needs.",
                                                       s.method == LearnMethod::Dtt ? "method=dtt" : "cascades"),
                          ("%s (set \"negatives\" to folders of images without the object)", e.what()));
        return FALSE;
      }
    }
    dtt::OnlineOptions o;
    o.features.num_features = s.features;
    o.min_difference = s.min_difference;
    o.max_templates = s.max_templates;
    o.keep_views = rebuild;
    std::shared_ptr<dtt::learn::TemplateRefiner> refiner;
    if (s.method == LearnMethod::Dtt) {
      refiner = std::make_shared<dtt::learn::TemplateRefiner>();
      refiner->pool = *pool;
      std::vector<std::string> sources = splitList(s.negatives);
      if (sources.empty()) sources.push_back(dtt::learn::defaultNegativeFolder());
      refiner->backgrounds = dtt::learn::loadBackgrounds(sources);
    }
    auto learner = std::make_unique<dtt::OnlineLearner>(std::move(model), s.object, o, refiner);
    GST_INFO_OBJECT(trans, "learning \"%s\" into %s: %d templates so far", s.object.c_str(), s.model_path.c_str(),
                    learner->templates());
    impl->templates = learner->templates();
    {
      std::lock_guard<std::mutex> lock(impl->model_mutex);
      impl->learner = std::move(learner);
    }
    impl->regions = std::move(regions);
    {
      std::lock_guard<std::mutex> lock(impl->control_mutex);
      impl->pool = pool;
      impl->rebuild_cascades = rebuild;
      impl->cascades_current = true;
      impl->worker = std::make_unique<DttSerialWorker>();
      impl->unsaved = replaced ? 1 : 0;  // the file still has the old templates
    }
    impl->frame = 0;
    impl->warned_no_region = false;
    impl->learnt = 0;
    impl->frames_learning = 0;
    impl->learn_ms = 0;
    impl->saves = 0;
    GST_OBJECT_LOCK(trans);
    impl->started = true;
    GST_OBJECT_UNLOCK(trans);
    return TRUE;
  });
}

// What is left unsaved is saved (and waited for) before the element lets go of the stream:
// learnt templates are never lost to a stop.
void finishLearning(GstDttLearn* self) {
  DttLearnImpl* impl = self->impl;
  std::lock_guard<std::mutex> lock(impl->control_mutex);
  if (!impl->worker) return;
  learningStopped(self);
  impl->worker->waitIdle();
}

gboolean stop(GstBaseTransform* trans) {
  GstDttLearn* self = DTT_LEARN(trans);
  DttLearnImpl* impl = self->impl;
  return dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
    finishLearning(self);
    {
      std::lock_guard<std::mutex> lock(impl->control_mutex);
      impl->worker.reset();  // after the jobs still queued
      impl->pool.reset();
    }
    GST_OBJECT_LOCK(trans);
    impl->started = false;
    GST_OBJECT_UNLOCK(trans);
    std::lock_guard<std::mutex> lock(impl->model_mutex);
    impl->learner.reset();
    impl->regions.clear();
    return TRUE;
  });
}

gboolean sinkEvent(GstBaseTransform* trans, GstEvent* event) {
  if (GST_EVENT_TYPE(event) == GST_EVENT_EOS) {
    // The file is complete before EOS goes on, so an application that quits on EOS has it.
    dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
      finishLearning(DTT_LEARN(trans));
      return TRUE;
    });
  }
  return GST_BASE_TRANSFORM_CLASS(gst_dtt_learn_parent_class)->sink_event(trans, event);
}

// The region of this frame as a mask of the frame's size; empty when there is none.
cv::Mat regionMask(GstDttLearn* self, GstBuffer* buf, const Settings& s, const cv::Mat& image, cv::Rect* box) {
  DttLearnImpl* impl = self->impl;
  const cv::Size size = image.size();
  const cv::Rect frame_rect(0, 0, size.width, size.height);
  auto rectMask = [&](cv::Rect r) {
    r &= frame_rect;
    *box = r;
    cv::Mat m = cv::Mat::zeros(size, CV_8U);
    if (r.area() > 0) m(r).setTo(255);
    return m;
  };
  switch (s.source) {
    case RegionSource::Rect: return rectMask(s.rect);
    case RegionSource::File: {
      const guint64 f = impl->frame;
      if (f >= impl->regions.size() || !impl->regions[f].present()) return cv::Mat();
      cv::Mat m = impl->regions[f].mask(size);
      *box = cv::boundingRect(m);
      return m;
    }
    case RegionSource::Auto: {
      cv::Mat m = dtt::autoMask(image);
      *box = cv::boundingRect(m);
      // The whole frame is no object on a background: the background was not uniform.
      if (box->area() > 0.9 * size.area()) return cv::Mat();
      return m;
    }
    case RegionSource::Roi: {
      const std::string want = s.roi_type.empty() ? s.object : s.roi_type;
      const GQuark want_q = g_quark_from_string(want.c_str());
      GstVideoRegionOfInterestMeta* only = nullptr;
      GstVideoRegionOfInterestMeta* named = nullptr;
      int count = 0;
      gpointer state = nullptr;
      while (GstMeta* meta = gst_buffer_iterate_meta_filtered(buf, &state, GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE)) {
        auto* roi = reinterpret_cast<GstVideoRegionOfInterestMeta*>(meta);
        ++count;
        only = roi;
        if (roi->roi_type == want_q && (!named || roi->w * roi->h > named->w * named->h)) named = roi;
      }
      GstVideoRegionOfInterestMeta* use = named ? named : (count == 1 && s.roi_type.empty() ? only : nullptr);
      if (!use) return cv::Mat();
      return rectMask(cv::Rect(static_cast<int>(use->x), static_cast<int>(use->y), static_cast<int>(use->w),
                               static_cast<int>(use->h)));
    }
  }
  return cv::Mat();
}

void postTemplate(GstDttLearn* self, const dtt::OnlineStep& step, const std::string& object, guint64 frame,
                  GstClockTime pts, const cv::Rect& box) {
  GstStructure* s = gst_structure_new(
      "dttlearn-template", "object", G_TYPE_STRING, object.c_str(), "templates", G_TYPE_INT, step.templates,
      "template-id", G_TYPE_INT, step.template_id, "difference", G_TYPE_FLOAT, step.difference, "frame", G_TYPE_UINT64,
      frame, "timestamp", G_TYPE_UINT64, static_cast<guint64>(pts), "x", G_TYPE_INT, box.x, "y", G_TYPE_INT, box.y,
      "width", G_TYPE_INT, box.width, "height", G_TYPE_INT, box.height, "ms", G_TYPE_DOUBLE, step.ms, nullptr);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

GstFlowReturn transformIp(GstBaseTransform* trans, GstBuffer* buf) {
  GstDttLearn* self = DTT_LEARN(trans);
  DttLearnImpl* impl = self->impl;
  GstVideoFilter* filter = GST_VIDEO_FILTER(trans);
  return dttGuard(GST_ELEMENT(trans), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(trans);
    const Settings s = impl->settings;
    GST_OBJECT_UNLOCK(trans);
    const guint64 frame = impl->frame;
    const bool past_frames = s.learn_frames > 0 && frame >= s.learn_frames;
    if (past_frames && frame == s.learn_frames && s.learning) {
      // The last frame to learn from has gone by: as if learning had been turned off.
      std::lock_guard<std::mutex> lock(impl->control_mutex);
      learningStopped(self);
    }
    const bool learning = s.learning && !past_frames;
    auto status = std::make_shared<DttLearnStatus>();
    status->object = s.object;
    status->learning = learning;
    status->templates = impl->templates;
    const bool may_have_region = s.source != RegionSource::File ||
                                 (frame < impl->regions.size() && impl->regions[frame].present());
    if (learning && may_have_region) {
      DttMappedFrame mapped(&filter->in_info, buf, GST_MAP_READ);
      if (!mapped.ok()) {
        GST_ELEMENT_ERROR(trans, STREAM, FAILED, ("Could not map the frame for reading."), (nullptr));
        return GST_FLOW_ERROR;
      }
      // Colour where the frame has it, for the templates' colour samples.
      cv::Mat image = dttColorImage(mapped.frame());
      if (image.empty()) image = dttAnalysisImage(mapped.frame());
      cv::Rect box;
      const cv::Mat mask = regionMask(self, buf, s, image, &box);
      if (mask.empty() || box.area() == 0) {
        if (!impl->warned_no_region && s.source != RegionSource::File) {
          impl->warned_no_region = true;
          GST_INFO_OBJECT(trans, "frame %" G_GUINT64_FORMAT ": no region of the object to learn from", frame);
        }
      } else {
        dtt::OnlineStep step;
        {
          std::lock_guard<std::mutex> lock(impl->model_mutex);
          impl->learner->setMinDifference(s.min_difference);
          impl->learner->setMaxTemplates(s.max_templates);
          step = impl->learner->learn(image, mask, static_cast<int>(std::min<guint64>(frame, G_MAXINT)));
        }
        impl->frames_learning++;
        impl->learn_ms = impl->learn_ms.load() + step.ms;
        impl->templates = step.templates;
        status->has_region = true;
        status->region = box;
        status->templates = step.templates;
        status->difference = step.difference;
        GST_LOG_OBJECT(trans, "frame %" G_GUINT64_FORMAT ": %s, %.1f %% different, %.1f ms", frame,
                       dtt::outcomeName(step.outcome), step.difference, step.ms);
        if (step.outcome == dtt::OnlineStep::Kept) {
          status->kept = true;
          ++impl->learnt;
          postTemplate(self, step, s.object, frame, GST_BUFFER_PTS(buf), box);
          std::lock_guard<std::mutex> lock(impl->control_mutex);
          impl->cascades_current = false;
          if (++impl->unsaved >= static_cast<int>(s.save_every) && s.save_every > 0) postSave(self);
        }
      }
    }
    impl->frame++;
    dttLearnMeta().attach(buf, std::move(status));
    return GST_FLOW_OK;
  });
}

gboolean setInfo(GstVideoFilter*, GstCaps*, GstVideoInfo*, GstCaps*, GstVideoInfo*) { return TRUE; }

void finalize(GObject* object) {
  delete DTT_LEARN(object)->impl;
  G_OBJECT_CLASS(gst_dtt_learn_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_learn_class_init(GstDttLearnClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_learn_debug, "dttlearn", 0, "dtt online learning");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  klass->rebuild_cascades = rebuildCascadesAction;
  auto install = [&](guint id, GParamSpec* spec) { g_object_class_install_property(gobject, id, spec); };
  install(PROP_OBJECT, g_param_spec_string("object", "Object", "Name of the object to learn (required)", nullptr,
                                           DTT_PARAM_READY));
  install(PROP_MODEL, g_param_spec_string("model", "Model",
                                          "Model file to learn into (required). An existing file keeps its other "
                                          "objects, and the object's templates so far count as learnt; written "
                                          "atomically",
                                          nullptr, DTT_PARAM_READY));
  install(PROP_MIN_DIFFERENCE,
          g_param_spec_float("min-difference", "Minimum difference",
                             "Keep a frame's template only when it differs by at least this many percent from every "
                             "template of the object (the DTT paper's 6 %)",
                             0.0f, 100.0f, 6.0f, DTT_PARAM_PLAYING));
  install(PROP_METHOD, g_param_spec_enum("method", "Method", "How each template's features are chosen",
                                         learnMethodType(), static_cast<gint>(LearnMethod::Line2d), DTT_PARAM_READY));
  install(PROP_LEARNING, g_param_spec_boolean("learning", "Learning",
                                              "Learn from the frames; off, frames pass untouched (turning it off "
                                              "saves, and rebuilds the cascades when there are any)",
                                              TRUE, DTT_PARAM_PLAYING));
  install(PROP_MAX_TEMPLATES, g_param_spec_int("max-templates", "Max templates",
                                               "Stop adding templates once the object has this many (0 = no limit)",
                                               0, G_MAXINT, 1000, DTT_PARAM_PLAYING));
  install(PROP_REGION_SOURCE, g_param_spec_enum("region-source", "Region source", "Where the object is in each frame",
                                                regionSourceType(), static_cast<gint>(RegionSource::Roi),
                                                DTT_PARAM_READY));
  install(PROP_RECT, g_param_spec_string("rect", "Rectangle",
                                         "The object's region for region-source=rect: x,y,w,h in pixels (clipped to "
                                         "the frame)",
                                         nullptr, DTT_PARAM_PLAYING));
  install(PROP_REGIONS, g_param_spec_string("regions", "Regions file",
                                            "For region-source=file: one line a frame (line 1 = the first frame this "
                                            "element sees), x,y,w,h or a polygon x1,y1,...; NaN or zeros = not there",
                                            nullptr, DTT_PARAM_READY));
  install(PROP_ROI_TYPE, g_param_spec_string("roi-type", "ROI type",
                                             "For region-source=roi: the ROI type to learn from (default: the "
                                             "object's name, or the frame's only ROI)",
                                             nullptr, DTT_PARAM_READY));
  install(PROP_SAVE_EVERY, g_param_spec_uint("save-every", "Save every",
                                             "Save the model after this many new templates (0 = only at EOS and "
                                             "stop); saving runs in a background thread",
                                             0, G_MAXUINT, 10, DTT_PARAM_PLAYING));
  install(PROP_FEATURES, g_param_spec_int("features", "Features", "Features per template", 8, 4096, 63,
                                          DTT_PARAM_READY));
  install(PROP_REPLACE, g_param_spec_boolean("replace", "Replace",
                                             "Start the object over: drop the templates it has in the model file",
                                             FALSE, DTT_PARAM_READY));
  install(PROP_CASCADES, g_param_spec_boolean("cascades", "Cascades",
                                              "Build the object's DTT-OPT cascades (and calibrate the model) in the "
                                              "background when learning stops: at EOS, on learning=false, or on the "
                                              "rebuild-cascades action. Always on when the object has cascades",
                                              FALSE, DTT_PARAM_READY));
  install(PROP_NEGATIVES, g_param_spec_string("negatives", "Negatives",
                                              "Comma list of image/video files or folders without the object, for "
                                              "method=dtt and cascades (default: the opencv-doc package's images)",
                                              nullptr, DTT_PARAM_READY));
  install(PROP_LEARN_FRAMES, g_param_spec_uint64("learn-frames", "Learn frames",
                                                  "Learn from the first N frames only (0 = all), then save and pass "
                                                  "the rest untouched: learn from a clip's first half, or from the "
                                                  "first seconds of a camera",
                                                  0, G_MAXUINT64, 0, DTT_PARAM_READY));
  install(PROP_TEMPLATES, g_param_spec_int("templates", "Templates", "The object's templates now", 0, G_MAXINT, 0,
                                           DTT_PARAM_STATS));
  install(PROP_LEARNT, g_param_spec_uint64("learnt", "Learnt", "Templates learnt since the element started", 0,
                                           G_MAXUINT64, 0, DTT_PARAM_STATS));
  install(PROP_SAVES, g_param_spec_uint64("saves", "Saves", "Model files written since the element started", 0,
                                          G_MAXUINT64, 0, DTT_PARAM_STATS));
  install(PROP_LEARN_MS, g_param_spec_double("learn-ms", "Learning time",
                                             "Mean milliseconds of learning per frame with a region", 0, G_MAXDOUBLE,
                                             0, DTT_PARAM_STATS));
  learn_signals[SIGNAL_REBUILD_CASCADES] = g_signal_new(
      "rebuild-cascades", G_TYPE_FROM_CLASS(klass), static_cast<GSignalFlags>(G_SIGNAL_RUN_LAST | G_SIGNAL_ACTION),
      G_STRUCT_OFFSET(GstDttLearnClass, rebuild_cascades), nullptr, nullptr, nullptr, G_TYPE_NONE, 0);

  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(DTT_ANALYSIS_FORMATS));
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT online learner", "Filter/Analyzer/Video",
      "Learns an object's templates from the frames while they play and saves them into a model file. Example: "
      "gst-launch-1.0 v4l2src ! videoconvert ! dttlearn object=mug model=mug.dtt region-source=rect "
      "rect=200,120,240,240 ! dttoverlay ! videoconvert ! autovideosink",
      "gst-dtt developers");
  trans->start = start;
  trans->stop = stop;
  trans->transform_ip = transformIp;
  trans->sink_event = sinkEvent;
  GST_VIDEO_FILTER_CLASS(klass)->set_info = setInfo;
  gst_type_mark_as_plugin_api(learnMethodType(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(regionSourceType(), static_cast<GstPluginAPIFlags>(0));
}

static void gst_dtt_learn_init(GstDttLearn* self) {
  self->impl = new DttLearnImpl();
}
