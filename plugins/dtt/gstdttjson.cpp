/**
 * SECTION:element-dttjson
 * @title: dttjson
 *
 * Writes one JSON line per frame: {"frame", "pts", "width", "height", "objects": [...]} where
 * each object has the fields of dtt-detect's detections (object, score, box [x, y, w, h] in
 * pixels, template_id, rotation, scale, view_id and pose when there is one). Passes the
 * buffers through untouched. With post-messages=true it also posts a "dtt-detections" element
 * message per frame, whose "objects" list holds the same records as structures (field names as in
 * the JSON, "box" and the pose's "R" and "t" as arrays, the pose as a nested structure).
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttgradient ! dttmatch model=part.dtt ! dttnms ! dttjson location=detections.jsonl ! fakesink
 * ]|
 */
#include "elements.hpp"

#include "frame_record.hpp"

#include <gst/base/gstbasetransform.h>
#include <gst/video/video.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

GST_DEBUG_CATEGORY_STATIC(dtt_json_debug);
#define GST_CAT_DEFAULT dtt_json_debug

struct DttJsonImpl {
  std::string location = "-";  // under the object lock
  bool post_messages = false;
  FILE* out = nullptr;         // streaming state
  bool own_file = false;
  guint64 frame = 0;
  GstVideoInfo info;
  bool have_info = false;
};

struct GstDttJson {
  GstBaseTransform parent;
  DttJsonImpl* impl;
};
struct GstDttJsonClass {
  GstBaseTransformClass parent_class;
};

G_DEFINE_TYPE(GstDttJson, gst_dtt_json, GST_TYPE_BASE_TRANSFORM)
#define DTT_JSON(o) (reinterpret_cast<GstDttJson*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttjson, "dttjson", GST_RANK_NONE, gst_dtt_json_get_type())

enum { PROP_0, PROP_LOCATION, PROP_POST_MESSAGES };

namespace {

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  DttJsonImpl* impl = DTT_JSON(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_LOCATION: {
      const char* s = g_value_get_string(value);
      impl->location = s ? s : "-";
      break;
    }
    case PROP_POST_MESSAGES: impl->post_messages = g_value_get_boolean(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttJsonImpl* impl = DTT_JSON(object)->impl;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_LOCATION: g_value_set_string(value, impl->location.c_str()); break;
    case PROP_POST_MESSAGES: g_value_set_boolean(value, impl->post_messages); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

gboolean start(GstBaseTransform* trans) {
  DttJsonImpl* impl = DTT_JSON(trans)->impl;
  GST_OBJECT_LOCK(trans);
  const std::string location = impl->location;
  GST_OBJECT_UNLOCK(trans);
  impl->frame = 0;
  impl->have_info = false;
  if (location == "-") {
    impl->out = stdout;
    impl->own_file = false;
    return TRUE;
  }
  impl->out = std::fopen(location.c_str(), "w");
  if (!impl->out) {
    GST_ELEMENT_ERROR(trans, RESOURCE, OPEN_WRITE, ("Could not open \"%s\" for writing.", location.c_str()),
                      ("%s", std::strerror(errno)));
    return FALSE;
  }
  impl->own_file = true;
  return TRUE;
}

gboolean stop(GstBaseTransform* trans) {
  DttJsonImpl* impl = DTT_JSON(trans)->impl;
  if (impl->out && impl->own_file) std::fclose(impl->out);
  else if (impl->out) std::fflush(impl->out);
  impl->out = nullptr;
  return TRUE;
}

gboolean setCaps(GstBaseTransform* trans, GstCaps* in, GstCaps*) {
  DttJsonImpl* impl = DTT_JSON(trans)->impl;
  impl->have_info = gst_video_info_from_caps(&impl->info, in);
  return TRUE;
}

// The message's objects are the JSON records as structures, so both carry the same fields:
// strings, integers and doubles as such, arrays as GstValueArray, objects as structures.
void jsonToValue(const std::string& key, const nlohmann::json& j, GValue* v) {
  if (j.is_array()) {
    gst_value_array_init(v, static_cast<guint>(j.size()));
    for (const auto& e : j) {
      GValue ev = G_VALUE_INIT;
      jsonToValue(key, e, &ev);
      gst_value_array_append_and_take_value(v, &ev);
    }
  } else if (j.is_object()) {
    GstStructure* s = gst_structure_new_empty(key.c_str());
    for (auto it = j.begin(); it != j.end(); ++it) {
      GValue fv = G_VALUE_INIT;
      jsonToValue(it.key(), it.value(), &fv);
      gst_structure_take_value(s, it.key().c_str(), &fv);
    }
    g_value_init(v, GST_TYPE_STRUCTURE);
    g_value_take_boxed(v, s);
  } else if (j.is_string()) {
    g_value_init(v, G_TYPE_STRING);
    g_value_set_string(v, j.get_ref<const std::string&>().c_str());
  } else if (j.is_number_integer()) {
    g_value_init(v, G_TYPE_INT);
    g_value_set_int(v, j.get<int>());
  } else {
    g_value_init(v, G_TYPE_DOUBLE);
    g_value_set_double(v, j.is_number() ? j.get<double>() : 0.0);
  }
}

void postMessage(GstBaseTransform* trans, GstBuffer* buf, guint64 frame, const nlohmann::json& objects,
                 const std::string& line) {
  const GstClockTime ts = GST_BUFFER_PTS(buf);
  GST_OBJECT_LOCK(trans);
  const GstClockTime stream_time = gst_segment_to_stream_time(&trans->segment, GST_FORMAT_TIME, ts);
  const GstClockTime running_time = gst_segment_to_running_time(&trans->segment, GST_FORMAT_TIME, ts);
  GST_OBJECT_UNLOCK(trans);
  GValue list = G_VALUE_INIT;
  g_value_init(&list, GST_TYPE_LIST);
  for (const auto& o : objects) {
    GValue v = G_VALUE_INIT;
    jsonToValue("object", o, &v);
    gst_value_list_append_and_take_value(&list, &v);
  }
  GstStructure* s = gst_structure_new("dtt-detections", "timestamp", G_TYPE_UINT64, ts, "stream-time", G_TYPE_UINT64,
                                      stream_time, "running-time", G_TYPE_UINT64, running_time, "duration",
                                      G_TYPE_UINT64, GST_BUFFER_DURATION(buf), "frame", G_TYPE_UINT64, frame, "json",
                                      G_TYPE_STRING, line.c_str(), nullptr);
  gst_structure_take_value(s, "objects", &list);
  gst_element_post_message(GST_ELEMENT(trans), gst_message_new_element(GST_OBJECT(trans), s));
}

GstFlowReturn transformIp(GstBaseTransform* trans, GstBuffer* buf) {
  DttJsonImpl* impl = DTT_JSON(trans)->impl;
  return dttGuard(GST_ELEMENT(trans), GST_FLOW_ERROR, [&]() {
    GST_OBJECT_LOCK(trans);
    const bool post = impl->post_messages;
    GST_OBJECT_UNLOCK(trans);
    const guint64 frame = impl->frame++;
    const nlohmann::json j = dttFrameRecord(buf, frame, impl->have_info ? &impl->info : nullptr);
    const std::string line = j.dump();
    if (impl->out) {
      if (std::fprintf(impl->out, "%s\n", line.c_str()) < 0 || std::fflush(impl->out) != 0) {
        GST_ELEMENT_ERROR(trans, RESOURCE, WRITE, ("Could not write the detections."), ("%s", std::strerror(errno)));
        return GST_FLOW_ERROR;
      }
    }
    if (post) postMessage(trans, buf, frame, j["objects"], line);
    return GST_FLOW_OK;
  });
}

void finalize(GObject* object) {
  delete DTT_JSON(object)->impl;
  G_OBJECT_CLASS(gst_dtt_json_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_json_class_init(GstDttJsonClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_json_debug, "dttjson", 0, "dtt detections as JSON lines");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  g_object_class_install_property(gobject, PROP_LOCATION,
      g_param_spec_string("location", "Location", "File to write the JSON lines to; \"-\" for stdout", "-",
                          DTT_PARAM_READY));
  g_object_class_install_property(gobject, PROP_POST_MESSAGES,
      g_param_spec_boolean("post-messages", "Post messages",
                           "Also post a \"dtt-detections\" element message per frame (timestamp, stream-time, "
                           "running-time, duration, frame, objects, json)",
                           FALSE, DTT_PARAM_PLAYING));
  GstCaps* caps = gst_caps_from_string("video/x-raw(ANY)");
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT detections to JSON", "Filter/Analyzer/Video",
      "Writes the dtt detections of each frame as one JSON line (same fields as dtt-detect). Example: "
      "gst-launch-1.0 ... ! dttnms ! dttjson location=detections.jsonl post-messages=true ! fakesink",
      "gst-dtt developers");
  trans->start = start;
  trans->stop = stop;
  trans->set_caps = setCaps;
  trans->transform_ip = transformIp;
}

static void gst_dtt_json_init(GstDttJson* self) {
  self->impl = new DttJsonImpl();
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), TRUE);
}
