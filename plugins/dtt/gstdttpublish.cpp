/**
 * SECTION:element-dttpublish
 * @title: dttpublish
 *
 * Publishes each frame's detections to a message broker: MQTT through libmosquitto, or Kafka
 * through librdkafka (backend=kafka, where the build has it). The message is dttjson's record
 * for the frame with four fields more: "stream" (stream-id), "seq" (0, 1, ... from the start),
 * "running_time" (ns, or null) and "wall_clock" (ns since 1970 when the frame passed). Passes
 * the buffers through untouched.
 *
 * The broker never holds up the video: the messages wait in a queue of at most max-queue, the
 * element reconnects with backoff (0.25 s doubling to 8 s), and while the broker is away it
 * posts one warning (not an error) and, on its return, an info message. When the queue is full,
 * drop-policy=drop-oldest (the default) drops the oldest message; drop-policy=block makes the
 * streaming thread wait for room, for streams where every record matters. At EOS the element
 * waits up to flush-timeout for the queue to empty. The sent, queued and dropped properties
 * count the messages: sent + dropped + queued is the number of frames, at any moment.
 *
 * A malformed address, a bad topic or an unreadable TLS file fail the change to PAUSED with an
 * error; a broker that refuses the connection or is not there is a warning, and the element
 * keeps trying. The password is write-only and never logged.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=clip.avi ! decodebin ! videoconvert ! dttdetect model=part.dtt ! dttpublish address=broker:1883 stream-id=cam1 ! fakesink
 * ]|
 */
#include "elements.hpp"
#include "frame_record.hpp"

#include "dtt/publish/publisher.hpp"

#include <gst/base/gstbasetransform.h>
#include <gst/video/video.h>

#include <chrono>
#include <memory>
#include <mutex>

GST_DEBUG_CATEGORY_STATIC(dtt_publish_debug);
#define GST_CAT_DEFAULT dtt_publish_debug

namespace {

enum class Backend { Mqtt, Kafka };
constexpr const char* kDefaultTopic = "dtt/%s/detections";
constexpr const char* kDefaultKafkaTopic = "dtt.%s.detections";

struct Config {  // the properties, under the object lock
  Backend backend = Backend::Mqtt;
  std::string address = "localhost:1883";
  std::string topic = kDefaultTopic;
  std::string stream_id;  // empty: the element's name
  guint flush_timeout_ms = 5000;
  dtt::publish::Settings settings;
};

}  // namespace

struct DttPublishImpl {
  Config config;
  // Streaming state. `mutex` guards `publisher` against the stats getters.
  std::mutex mutex;
  std::unique_ptr<dtt::publish::Publisher> publisher;
  dtt::publish::Counters last;  // after stop: what the publisher counted
  std::string topic;            // with the stream id in
  std::string stream_id;
  guint flush_timeout_ms = 5000;
  guint64 frame = 0;
  GstVideoInfo info;
  bool have_info = false;
};

struct GstDttPublish {
  GstBaseTransform parent;
  DttPublishImpl* impl;
};
struct GstDttPublishClass {
  GstBaseTransformClass parent_class;
};

G_DEFINE_TYPE(GstDttPublish, gst_dtt_publish, GST_TYPE_BASE_TRANSFORM)
#define DTT_PUBLISH(o) (reinterpret_cast<GstDttPublish*>(o))

GST_ELEMENT_REGISTER_DEFINE(dttpublish, "dttpublish", GST_RANK_NONE, gst_dtt_publish_get_type())

enum {
  PROP_0,
  PROP_BACKEND,
  PROP_ADDRESS,
  PROP_TOPIC,
  PROP_STREAM_ID,
  PROP_QOS,
  PROP_CLIENT_ID,
  PROP_MAX_IN_FLIGHT,
  PROP_MAX_QUEUE,
  PROP_DROP_POLICY,
  PROP_FLUSH_TIMEOUT,
  PROP_USERNAME,
  PROP_PASSWORD,
  PROP_TLS,
  PROP_TLS_CA_FILE,
  PROP_TLS_CERT_FILE,
  PROP_TLS_KEY_FILE,
  PROP_TLS_INSECURE,
  PROP_SENT,
  PROP_QUEUED,
  PROP_DROPPED,
  PROP_CONNECTED,
};

namespace {

GType backendType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(Backend::Mqtt), "MQTT 3.1.1 through libmosquitto", "mqtt"},
      {static_cast<gint>(Backend::Kafka), "Kafka through librdkafka (if the build has it)", "kafka"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttPublishBackend", values));
  return type;
}

GType dropPolicyType() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {static_cast<gint>(dtt::publish::DropPolicy::Block),
       "Wait for room in the queue: no message lost, but a long broker outage stalls the stream", "block"},
      {static_cast<gint>(dtt::publish::DropPolicy::DropOldest), "Drop the oldest queued message: the video never waits",
       "drop-oldest"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type)) g_once_init_leave(&type, g_enum_register_static("GstDttPublishDropPolicy", values));
  return type;
}

std::string str(const GValue* v) {
  const char* s = g_value_get_string(v);
  return s ? s : "";
}

void setProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  Config& c = DTT_PUBLISH(object)->impl->config;
  dtt::publish::Settings& s = c.settings;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_BACKEND: c.backend = static_cast<Backend>(g_value_get_enum(value)); break;
    case PROP_ADDRESS: c.address = str(value); break;
    case PROP_TOPIC: c.topic = str(value); break;
    case PROP_STREAM_ID: c.stream_id = str(value); break;
    case PROP_QOS: s.qos = g_value_get_int(value); break;
    case PROP_CLIENT_ID: s.client_id = str(value); break;
    case PROP_MAX_IN_FLIGHT: s.max_in_flight = g_value_get_int(value); break;
    case PROP_MAX_QUEUE: s.max_queue = g_value_get_uint(value); break;
    case PROP_DROP_POLICY: s.drop_policy = static_cast<dtt::publish::DropPolicy>(g_value_get_enum(value)); break;
    case PROP_FLUSH_TIMEOUT: c.flush_timeout_ms = g_value_get_uint(value); break;
    case PROP_USERNAME: s.username = str(value); break;
    case PROP_PASSWORD: s.password = str(value); break;
    case PROP_TLS: s.tls = g_value_get_boolean(value); break;
    case PROP_TLS_CA_FILE: s.tls_ca_file = str(value); break;
    case PROP_TLS_CERT_FILE: s.tls_cert_file = str(value); break;
    case PROP_TLS_KEY_FILE: s.tls_key_file = str(value); break;
    case PROP_TLS_INSECURE: s.tls_insecure = g_value_get_boolean(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

dtt::publish::Counters counters(DttPublishImpl* impl) {
  std::lock_guard<std::mutex> lock(impl->mutex);
  return impl->publisher ? impl->publisher->counters() : impl->last;
}

void getProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  DttPublishImpl* impl = DTT_PUBLISH(object)->impl;
  if (id >= PROP_SENT) {
    const dtt::publish::Counters n = counters(impl);
    switch (id) {
      case PROP_SENT: g_value_set_uint64(value, n.sent); break;
      case PROP_QUEUED: g_value_set_uint64(value, n.queued); break;
      case PROP_DROPPED: g_value_set_uint64(value, n.dropped); break;
      case PROP_CONNECTED: g_value_set_boolean(value, n.connected); break;
      default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
    }
    return;
  }
  const Config& c = impl->config;
  const dtt::publish::Settings& s = c.settings;
  GST_OBJECT_LOCK(object);
  switch (id) {
    case PROP_BACKEND: g_value_set_enum(value, static_cast<gint>(c.backend)); break;
    case PROP_ADDRESS: g_value_set_string(value, c.address.c_str()); break;
    case PROP_TOPIC: g_value_set_string(value, c.topic.c_str()); break;
    case PROP_STREAM_ID: g_value_set_string(value, c.stream_id.c_str()); break;
    case PROP_QOS: g_value_set_int(value, s.qos); break;
    case PROP_CLIENT_ID: g_value_set_string(value, s.client_id.c_str()); break;
    case PROP_MAX_IN_FLIGHT: g_value_set_int(value, s.max_in_flight); break;
    case PROP_MAX_QUEUE: g_value_set_uint(value, static_cast<guint>(s.max_queue)); break;
    case PROP_DROP_POLICY: g_value_set_enum(value, static_cast<gint>(s.drop_policy)); break;
    case PROP_FLUSH_TIMEOUT: g_value_set_uint(value, c.flush_timeout_ms); break;
    case PROP_USERNAME: g_value_set_string(value, s.username.c_str()); break;
    case PROP_TLS: g_value_set_boolean(value, s.tls); break;
    case PROP_TLS_CA_FILE: g_value_set_string(value, s.tls_ca_file.c_str()); break;
    case PROP_TLS_CERT_FILE: g_value_set_string(value, s.tls_cert_file.c_str()); break;
    case PROP_TLS_KEY_FILE: g_value_set_string(value, s.tls_key_file.c_str()); break;
    case PROP_TLS_INSECURE: g_value_set_boolean(value, s.tls_insecure); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(object);
}

// The topic with the stream id in place of each %s, checked for what the broker would refuse.
std::string makeTopic(const std::string& pattern, const std::string& stream_id, Backend backend) {
  std::string t;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern.compare(i, 2, "%s") == 0) {
      t += stream_id;
      ++i;
    } else {
      t += pattern[i];
    }
  }
  auto bad = [&](const std::string& why) {
    return std::invalid_argument("topic \"" + pattern + "\" (\"" + t + "\" for stream \"" + stream_id + "\"): " + why);
  };
  if (t.empty()) throw bad("empty");
  if (backend == Backend::Mqtt) {
    if (t.find_first_of("+#") != std::string::npos) throw bad("'+' and '#' are for subscribing, not publishing");
    if (t.size() > 65535) throw bad("longer than MQTT allows");
  } else {
    if (t.size() > 249) throw bad("longer than Kafka's 249 characters");
    for (char ch : t)
      if (!(g_ascii_isalnum(ch) || ch == '.' || ch == '_' || ch == '-'))
        throw bad(std::string("Kafka topics take letters, digits, '.', '_' and '-' only, not '") + ch + "'");
  }
  return t;
}

void onConnection(GstElement* element, const std::string& where, guint max_queue, bool block,
                  const dtt::publish::ConnectionEvent& e) {
  if (e.connected) {
    GST_ELEMENT_INFO(element, RESOURCE, WRITE, ("Connected to the broker at %s.", where.c_str()), (nullptr));
    return;
  }
  GST_ELEMENT_WARNING(element, RESOURCE, WRITE,
                      ("Broker at %s unavailable; detections wait in a queue of at most %u, then %s.", where.c_str(),
                       max_queue, block ? "the stream waits (drop-policy=block)" : "the oldest are dropped"),
                      ("%s", e.reason.c_str()));
}

gboolean start(GstBaseTransform* trans) {
  DttPublishImpl* impl = DTT_PUBLISH(trans)->impl;
  GST_OBJECT_LOCK(trans);
  Config c = impl->config;
  GST_OBJECT_UNLOCK(trans);
  impl->frame = 0;
  impl->have_info = false;
  impl->flush_timeout_ms = c.flush_timeout_ms;
  impl->stream_id = c.stream_id.empty() ? std::string(GST_ELEMENT_NAME(trans)) : c.stream_id;
  return dttGuard(GST_ELEMENT(trans), FALSE, [&]() -> gboolean {
    try {
      const char* backend = c.backend == Backend::Kafka ? "kafka" : "mqtt";
      const dtt::publish::Endpoint ep = dtt::publish::parseAddress(c.address, c.backend == Backend::Kafka ? 9092 : 1883);
      c.settings.host = ep.host;
      c.settings.port = ep.port;
      // Kafka topics cannot hold '/': the default topic takes dots there.
      if (c.backend == Backend::Kafka && c.topic == kDefaultTopic) c.topic = kDefaultKafkaTopic;
      impl->topic = makeTopic(c.topic, impl->stream_id, c.backend);
      const std::string where = c.address;
      GstElement* element = GST_ELEMENT(trans);
      const auto max_queue = static_cast<guint>(c.settings.max_queue);
      const bool block = c.settings.drop_policy == dtt::publish::DropPolicy::Block;
      auto publisher = dtt::publish::makePublisher(
          backend, c.settings, [element, where, max_queue, block](const dtt::publish::ConnectionEvent& e) {
            onConnection(element, where, max_queue, block, e);
          });
      GST_INFO_OBJECT(trans, "publishing to %s %s, topic \"%s\", qos %d", backend, where.c_str(), impl->topic.c_str(),
                      c.settings.qos);
      std::lock_guard<std::mutex> lock(impl->mutex);
      impl->publisher = std::move(publisher);
      impl->last = {};
      return TRUE;
    } catch (const std::invalid_argument& e) {
      GST_ELEMENT_ERROR(trans, RESOURCE, SETTINGS, ("Invalid dttpublish settings: %s", e.what()), (nullptr));
      return FALSE;
    }
  });
}

// Stops the publisher: what is left counts as dropped. Idempotent.
void closePublisher(DttPublishImpl* impl) {
  std::lock_guard<std::mutex> lock(impl->mutex);
  if (!impl->publisher) return;
  impl->publisher->close();
  impl->last = impl->publisher->counters();
}

gboolean stop(GstBaseTransform* trans) {
  DttPublishImpl* impl = DTT_PUBLISH(trans)->impl;
  closePublisher(impl);
  std::unique_ptr<dtt::publish::Publisher> gone;
  {
    std::lock_guard<std::mutex> lock(impl->mutex);
    gone = std::move(impl->publisher);
  }
  GST_INFO_OBJECT(trans, "frames %" G_GUINT64_FORMAT ": sent %" G_GUINT64_FORMAT ", dropped %" G_GUINT64_FORMAT,
                  impl->last.accepted, impl->last.sent, impl->last.dropped);
  return TRUE;
}

gboolean setCaps(GstBaseTransform* trans, GstCaps* in, GstCaps*) {
  DttPublishImpl* impl = DTT_PUBLISH(trans)->impl;
  impl->have_info = gst_video_info_from_caps(&impl->info, in);
  return TRUE;
}

GstFlowReturn transformIp(GstBaseTransform* trans, GstBuffer* buf) {
  DttPublishImpl* impl = DTT_PUBLISH(trans)->impl;
  return dttGuard(GST_ELEMENT(trans), GST_FLOW_ERROR, [&]() {
    const guint64 frame = impl->frame++;
    nlohmann::json j = dttFrameRecord(buf, frame, impl->have_info ? &impl->info : nullptr);
    GST_OBJECT_LOCK(trans);
    const GstClockTime rt = gst_segment_to_running_time(&trans->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(buf));
    GST_OBJECT_UNLOCK(trans);
    j["stream"] = impl->stream_id;
    j["seq"] = frame;
    j["running_time"] = GST_CLOCK_TIME_IS_VALID(rt) ? nlohmann::json(rt) : nlohmann::json(nullptr);
    j["wall_clock"] = static_cast<guint64>(g_get_real_time()) * 1000u;
    dtt::publish::Publisher* p = impl->publisher.get();  // set in start, reset in stop: not while streaming
    if (p) p->publish({impl->topic, j.dump()});
    return GST_FLOW_OK;
  });
}

gboolean sinkEvent(GstBaseTransform* trans, GstEvent* event) {
  DttPublishImpl* impl = DTT_PUBLISH(trans)->impl;
  if (GST_EVENT_TYPE(event) == GST_EVENT_EOS && impl->publisher) {
    if (!impl->publisher->flush(std::chrono::milliseconds(impl->flush_timeout_ms))) {
      const dtt::publish::Counters n = impl->publisher->counters();
      GST_ELEMENT_WARNING(trans, RESOURCE, WRITE,
                          ("%" G_GUINT64_FORMAT " detection messages not delivered within flush-timeout (%u ms).",
                           n.queued, impl->flush_timeout_ms),
                          (nullptr));
    }
  }
  return GST_BASE_TRANSFORM_CLASS(gst_dtt_publish_parent_class)->sink_event(trans, event);
}

GstStateChangeReturn changeState(GstElement* element, GstStateChange transition) {
  // A streaming thread waiting for room (drop-policy=block) must let go before the pads stop.
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) closePublisher(DTT_PUBLISH(element)->impl);
  return GST_ELEMENT_CLASS(gst_dtt_publish_parent_class)->change_state(element, transition);
}

void finalize(GObject* object) {
  delete DTT_PUBLISH(object)->impl;
  G_OBJECT_CLASS(gst_dtt_publish_parent_class)->finalize(object);
}

}  // namespace

static void gst_dtt_publish_class_init(GstDttPublishClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* trans = GST_BASE_TRANSFORM_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(dtt_publish_debug, "dttpublish", 0, "dtt detections to a message broker");
  gobject->set_property = setProperty;
  gobject->get_property = getProperty;
  gobject->finalize = finalize;
  auto install = [&](guint id, GParamSpec* spec) { g_object_class_install_property(gobject, id, spec); };
  const dtt::publish::Settings d;
  install(PROP_BACKEND, g_param_spec_enum("backend", "Backend", "Which broker protocol", backendType(),
                                          static_cast<gint>(Backend::Mqtt), DTT_PARAM_READY));
  install(PROP_ADDRESS, g_param_spec_string("address", "Address",
                                            "Broker as HOST:PORT or [IPv6]:PORT (port default 1883 for MQTT, 9092 "
                                            "for Kafka)",
                                            "localhost:1883", DTT_PARAM_READY));
  install(PROP_TOPIC, g_param_spec_string("topic", "Topic",
                                          "Topic to publish to; each %s becomes the stream-id (Kafka: letters, "
                                          "digits, '.', '_', '-'; the default is dtt.%s.detections there)",
                                          kDefaultTopic, DTT_PARAM_READY));
  install(PROP_STREAM_ID, g_param_spec_string("stream-id", "Stream id",
                                              "Names the stream in the topic and in each message (empty: the "
                                              "element's name)",
                                              "", DTT_PARAM_READY));
  install(PROP_QOS, g_param_spec_int("qos", "QoS",
                                     "MQTT quality of service: 0 at most once, 1 at least once, 2 exactly once "
                                     "(Kafka: acks 0, 1, all)",
                                     0, 2, d.qos, DTT_PARAM_READY));
  install(PROP_CLIENT_ID, g_param_spec_string("client-id", "Client id",
                                              "Client identifier at the broker (empty: gst-dtt-PID-N)", "",
                                              DTT_PARAM_READY));
  install(PROP_MAX_IN_FLIGHT, g_param_spec_int("max-in-flight", "Max in flight",
                                               "Messages handed to the broker and not yet acknowledged", 1, 65535,
                                               d.max_in_flight, DTT_PARAM_READY));
  install(PROP_MAX_QUEUE, g_param_spec_uint("max-queue", "Max queue",
                                            "Messages that wait while the broker is slow or away (then drop-policy)",
                                            1, 1000000, static_cast<guint>(d.max_queue), DTT_PARAM_READY));
  install(PROP_DROP_POLICY, g_param_spec_enum("drop-policy", "Drop policy", "What a full queue does", dropPolicyType(),
                                              static_cast<gint>(dtt::publish::DropPolicy::DropOldest),
                                              DTT_PARAM_READY));
  install(PROP_FLUSH_TIMEOUT, g_param_spec_uint("flush-timeout", "Flush timeout",
                                                "How long EOS waits for the queue to empty, in ms", 0, 600000, 5000,
                                                DTT_PARAM_READY));
  install(PROP_USERNAME, g_param_spec_string("username", "Username", "User name at the broker (empty: none)", "",
                                             DTT_PARAM_READY));
  install(PROP_PASSWORD, g_param_spec_string("password", "Password",
                                             "Password at the broker; write-only, never logged", "",
                                             static_cast<GParamFlags>(G_PARAM_WRITABLE | G_PARAM_STATIC_STRINGS |
                                                                      GST_PARAM_MUTABLE_READY)));
  install(PROP_TLS, g_param_spec_boolean("tls", "TLS",
                                         "Connect with TLS (implied by any tls-*-file; without tls-ca-file the "
                                         "system's certificates verify the broker)",
                                         FALSE, DTT_PARAM_READY));
  install(PROP_TLS_CA_FILE, g_param_spec_string("tls-ca-file", "TLS CA file",
                                                "PEM file of the certificate authorities that verify the broker", "",
                                                DTT_PARAM_READY));
  install(PROP_TLS_CERT_FILE, g_param_spec_string("tls-cert-file", "TLS certificate file",
                                                  "PEM client certificate (with tls-key-file)", "", DTT_PARAM_READY));
  install(PROP_TLS_KEY_FILE, g_param_spec_string("tls-key-file", "TLS key file",
                                                 "PEM private key of the client certificate", "", DTT_PARAM_READY));
  install(PROP_TLS_INSECURE, g_param_spec_boolean("tls-insecure", "TLS insecure",
                                                  "Do not check the broker's host name against its certificate "
                                                  "(test setups only)",
                                                  FALSE, DTT_PARAM_READY));
  install(PROP_SENT, g_param_spec_uint64("sent", "Sent", "Messages the broker acknowledged (QoS 0: written)", 0,
                                         G_MAXUINT64, 0, DTT_PARAM_STATS));
  install(PROP_QUEUED, g_param_spec_uint64("queued", "Queued", "Messages waiting or in flight now", 0, G_MAXUINT64, 0,
                                           DTT_PARAM_STATS));
  install(PROP_DROPPED, g_param_spec_uint64("dropped", "Dropped",
                                            "Messages dropped: by drop-oldest, lost with a connection (QoS 0), "
                                            "refused, or left at stop",
                                            0, G_MAXUINT64, 0, DTT_PARAM_STATS));
  install(PROP_CONNECTED, g_param_spec_boolean("connected", "Connected", "Whether the broker is connected now", FALSE,
                                               DTT_PARAM_STATS));
  GstCaps* caps = gst_caps_from_string("video/x-raw(ANY)");
  gst_element_class_add_pad_template(element, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(element, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);
  gst_element_class_set_static_metadata(element, "DTT detections to a message broker", "Filter/Analyzer/Video",
      "Publishes the dtt detections of each frame (dttjson's record, with stream, seq, running_time and wall_clock) "
      "to MQTT or Kafka, from a bounded queue. Example: gst-launch-1.0 ... ! dttnms ! dttpublish "
      "address=localhost:1883 stream-id=cam1 ! fakesink",
      "gst-dtt developers");
  element->change_state = changeState;
  trans->start = start;
  trans->stop = stop;
  trans->set_caps = setCaps;
  trans->sink_event = sinkEvent;
  trans->transform_ip = transformIp;
}

static void gst_dtt_publish_init(GstDttPublish* self) {
  self->impl = new DttPublishImpl();
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), TRUE);
}
