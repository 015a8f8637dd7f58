// dttpublish against a real mosquitto broker on a loopback port of its own (and, with librdkafka,
// against librdkafka's in-process mock cluster): content equal to dttjson's lines, a broker
// killed and restarted mid-stream, full queues, bad settings and refused connections.
#include "gst_test_util.hpp"
#include "mqtt_testing.hpp"

#include <gst/app/gstappsrc.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <functional>
#include <set>
#include <thread>

#ifdef DTT_HAVE_KAFKA
#include <librdkafka/rdkafka.h>
#include <librdkafka/rdkafka_mock.h>
#endif

using namespace dtt::test;
using dtt::publish::testing::Broker;
using dtt::publish::testing::Subscriber;

namespace {

const cv::Size kSize(320, 240);
const cv::Point kAt(120, 90);

std::string modelPath() {
  static const std::string path = makeModel(scratchDir() + "/publish-arrow.dtt");
  return path;
}

std::string brokerDir(const std::string& name) {
  const std::string d = scratchDir() + "/" + name;
  g_mkdir_with_parents(d.c_str(), 0755);
  for (const char* f : {"/mosquitto.db", "/mosquitto.log"}) std::remove((d + f).c_str());
  return d;
}

guint64 stat(GstElement* e, const char* name) {
  guint64 v = 0;
  g_object_get(e, name, &v, nullptr);
  return v;
}

// What a pipeline run left on the bus, besides EOS.
struct PlayResult {
  std::string error;  // "" on EOS, "timeout" if neither came
  std::vector<std::string> warnings, infos;
};

std::string text(GstMessage* m) {
  GError* err = nullptr;
  gchar* dbg = nullptr;
  if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) gst_message_parse_error(m, &err, &dbg);
  else if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING) gst_message_parse_warning(m, &err, &dbg);
  else gst_message_parse_info(m, &err, &dbg);
  std::string t = std::string(err ? err->message : "") + " | " + (dbg ? dbg : "");
  if (err) g_error_free(err);
  g_free(dbg);
  return t;
}

// Plays `pipe` to EOS or error, calling `tick(seconds since PLAYING)` about every 20 ms.
PlayResult play(GstElement* pipe, double timeout_s, const std::function<void(double)>& tick = {}) {
  PlayResult r;
  r.error = "timeout";
  if (gst_element_set_state(pipe, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) r.error = "state change failed";
  GstBus* bus = gst_element_get_bus(pipe);
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t > timeout_s) break;
    if (tick) tick(t);
    GstMessage* m = gst_bus_timed_pop_filtered(
        bus, 20 * GST_MSECOND,
        static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR | GST_MESSAGE_WARNING | GST_MESSAGE_INFO));
    if (!m) continue;
    const GstMessageType type = GST_MESSAGE_TYPE(m);
    if (type == GST_MESSAGE_EOS) r.error = "";
    else if (type == GST_MESSAGE_ERROR) r.error = text(m);
    else if (type == GST_MESSAGE_WARNING) r.warnings.push_back(text(m));
    else r.infos.push_back(text(m));
    gst_message_unref(m);
    if (type == GST_MESSAGE_EOS || type == GST_MESSAGE_ERROR) break;
  }
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  return r;
}

std::set<guint64> seqs(const std::vector<dtt::publish::testing::Received>& got, std::size_t* duplicates = nullptr) {
  std::set<guint64> s;
  std::size_t dup = 0;
  for (const auto& m : got)
    if (!s.insert(nlohmann::json::parse(m.payload)["seq"].get<guint64>()).second) ++dup;
  if (duplicates) *duplicates = dup;
  return s;
}

// A live 30 fps stream of `frames` frames through dttpublish to a paced sink that counts.
GstElement* liveStream(const std::string& publish_props, int frames, guint* passed) {
  GstElement* pipe = launch("videotestsrc is-live=true num-buffers=" + std::to_string(frames) +
                            " ! video/x-raw,width=160,height=120,framerate=30/1 ! dttgradient ! dttpublish name=pub " +
                            publish_props + " ! fakesink name=sink sync=true signal-handoffs=true");
  GstElement* sink = byName(pipe, "sink");
  g_signal_connect(sink, "handoff", G_CALLBACK(+[](GstElement*, GstBuffer*, GstPad*, gpointer n) {
                     g_atomic_int_inc(static_cast<guint*>(n));
                   }),
                   passed);
  gst_object_unref(sink);
  return pipe;
}

}  // namespace

TEST(Publish, EveryFrameArrivesInOrderEqualToDttJsonLines) {
  Broker broker(brokerDir("broker-content"));
  broker.start();
  Subscriber sub(broker.address(), "dtt/+/detections", "dtt-test-content");
  ASSERT_TRUE(sub.waitSubscribed(std::chrono::seconds(5)));
  const std::string jsonl = scratchDir() + "/publish-content.jsonl";
  const int kFrames = 20;
  GstElement* pipe = launch("appsrc name=src format=time caps=\"" + rawCaps(GST_VIDEO_FORMAT_BGR, 320, 240) +
                            "\" ! dttmatch model=" + modelPath() + " ! dttnms ! dttjson location=" + jsonl +
                            " ! dttpublish name=pub address=" + broker.address() +
                            " stream-id=cam7 qos=1 ! fakesink");
  GstElement* src = byName(pipe, "src");
  GstElement* pub = byName(pipe, "pub");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  for (int i = 0; i < kFrames; ++i) {
    GstBuffer* b = frameBuffer(makeFrame(kSize, {kAt + cv::Point(4 * i - 40, 0)}, 20 + i), GST_VIDEO_FORMAT_BGR);
    GST_BUFFER_PTS(b) = i * GST_SECOND / 30;
    GST_BUFFER_DURATION(b) = GST_SECOND / 30;
    ASSERT_EQ(gst_app_src_push_buffer(GST_APP_SRC(src), b), GST_FLOW_OK);
  }
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  const PlayResult r = play(pipe, 60);
  ASSERT_EQ(r.error, "");
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_EQ(stat(pub, "sent"), static_cast<guint64>(kFrames));
  EXPECT_EQ(stat(pub, "dropped"), 0u);
  EXPECT_EQ(stat(pub, "queued"), 0u);
  ASSERT_TRUE(sub.waitFor(kFrames, std::chrono::seconds(5))) << sub.count() << " of " << kFrames;
  const auto got = sub.messages();
  std::ifstream f(jsonl);
  std::string line;
  int with_objects = 0;
  const auto now_ns = static_cast<guint64>(g_get_real_time()) * 1000u;
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(std::getline(f, line)) << "dttjson wrote fewer lines than frames";
    EXPECT_EQ(got[i].topic, "dtt/cam7/detections");
    nlohmann::json m = nlohmann::json::parse(got[i].payload);
    EXPECT_EQ(m["seq"], i);  // in order
    EXPECT_EQ(m["stream"], "cam7");
    EXPECT_EQ(m["running_time"], m["pts"]);  // a segment from 0
    const auto wall = m["wall_clock"].get<guint64>();
    EXPECT_LE(wall, now_ns);
    EXPECT_GT(wall + 600 * GST_SECOND, now_ns);
    for (const char* k : {"seq", "stream", "running_time", "wall_clock"}) m.erase(k);
    EXPECT_EQ(m, nlohmann::json::parse(line)) << "frame " << i;
    with_objects += !m["objects"].empty();
  }
  EXPECT_GE(with_objects, kFrames / 2) << "the frames should hold detections to compare";
  EXPECT_EQ(got.size(), static_cast<std::size_t>(kFrames));
  gst_object_unref(src);
  gst_object_unref(pub);
  gst_object_unref(pipe);
}

// QoS 1 and drop-policy=block: the broker goes away for a while and comes back; the video goes
// on, a warning and then an info tell of it, and every frame's message arrives.
TEST(Publish, BrokerRestartWithQos1AndBlockLosesNothing) {
  Broker broker(brokerDir("broker-restart"));
  broker.start();
  Subscriber sub(broker.address(), "dtt/+/detections", "dtt-test-restart");
  ASSERT_TRUE(sub.waitSubscribed(std::chrono::seconds(5)));
  const int kFrames = 75;
  guint passed = 0, at_kill = 0, at_restart = 0;
  GstElement* pipe = liveStream("address=" + broker.address() +
                                    " stream-id=cam1 qos=1 drop-policy=block max-queue=1000 flush-timeout=10000",
                                kFrames, &passed);
  GstElement* pub = byName(pipe, "pub");
  guint64 queued_while_away = 0;
  const PlayResult r = play(pipe, 30, [&](double t) {
    if (t > 0.7 && broker.running() && !at_kill) {
      at_kill = g_atomic_int_get(&passed);
      broker.stop();
    } else if (t > 1.5 && !broker.running() && !at_restart) {
      at_restart = g_atomic_int_get(&passed);
      queued_while_away = stat(pub, "queued");
      broker.start();
    }
  });
  ASSERT_EQ(r.error, "");
  ASSERT_GT(at_restart, 0u) << "the stream ended before the broker came back";
  EXPECT_GE(at_restart - at_kill, 10u) << "frames should keep flowing while the broker is away";
  EXPECT_GE(queued_while_away, 10u);
  EXPECT_EQ(passed, static_cast<guint>(kFrames));
  ASSERT_FALSE(r.warnings.empty()) << "no warning while the broker was away";
  EXPECT_NE(r.warnings.front().find(broker.address()), std::string::npos) << r.warnings.front();
  EXPECT_GE(r.infos.size(), 2u) << "an info on the first connect and on the reconnect";
  EXPECT_EQ(stat(pub, "sent"), static_cast<guint64>(kFrames));
  EXPECT_EQ(stat(pub, "dropped"), 0u);
  sub.waitFor(kFrames, std::chrono::seconds(10));
  std::size_t duplicates = 0;
  const auto s = seqs(sub.messages(), &duplicates);
  EXPECT_EQ(s.size(), static_cast<std::size_t>(kFrames)) << "messages lost across the restart";
  if (!s.empty()) {
    EXPECT_EQ(*s.begin(), 0u);
    EXPECT_EQ(*s.rbegin(), static_cast<guint64>(kFrames - 1));
  }
  RecordProperty("duplicates", static_cast<int>(duplicates));  // QoS 1 is at least once
  gst_object_unref(pub);
  gst_object_unref(pipe);
}

// drop-policy=drop-oldest with a small queue: the outage drops messages, never frames, and the
// counters add up.
TEST(Publish, DropOldestKeepsTheVideoGoingAndTheCountersAddUp) {
  for (int qos : {0, 1}) {
    Broker broker(brokerDir("broker-drop"));
    broker.start();
    const int kFrames = 60;
    guint passed = 0;
    GstElement* pipe = liveStream("address=" + broker.address() + " stream-id=cam2 qos=" + std::to_string(qos) +
                                      " max-queue=5 drop-policy=drop-oldest flush-timeout=5000",
                                  kFrames, &passed);
    GstElement* pub = byName(pipe, "pub");
    bool killed = false;
    const PlayResult r = play(pipe, 30, [&](double t) {
      if (t > 0.4 && !killed) {
        broker.stop();
        killed = true;
      } else if (t > 1.4 && !broker.running()) {
        broker.start();
      }
    });
    ASSERT_EQ(r.error, "") << "qos " << qos;
    EXPECT_EQ(passed, static_cast<guint>(kFrames)) << "qos " << qos;
    const guint64 sent = stat(pub, "sent"), dropped = stat(pub, "dropped");
    EXPECT_EQ(sent + dropped, static_cast<guint64>(kFrames)) << "qos " << qos;
    EXPECT_GE(dropped, 10u) << "a second away at 30 fps overflows a queue of 5 (qos " << qos << ")";
    EXPECT_GE(sent, 10u) << "qos " << qos;
    EXPECT_EQ(stat(pub, "queued"), 0u);
    gst_object_unref(pub);
    gst_object_unref(pipe);
  }
}

TEST(Publish, MalformedAddressOrTopicFailsAtStartNamingIt) {
  for (const std::string& props :
       {std::string("address=localhost:"), std::string("address=localhost:99999"), std::string("address=host:abc"),
        std::string("address=\"a b:1883\""), std::string("address=::1:1883"), std::string("topic=dtt/+/x"),
        std::string("backend=kafka topic=dtt/%s"), std::string("tls-ca-file=/nonexistent/ca.pem")}) {
    GstElement* pipe = launch("videotestsrc num-buffers=1 ! dttpublish " + props + " ! fakesink");
    EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE) << props;
    GstBus* bus = gst_element_get_bus(pipe);
    GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
    ASSERT_NE(m, nullptr) << props;
    const std::string t = text(m);
    const std::string value = props.substr(props.rfind('=') + 1);
    EXPECT_NE(t.find("Invalid dttpublish settings"), std::string::npos) << t;
    const std::string unquoted = value.front() == '"' ? value.substr(1, value.size() - 2) : value;
    EXPECT_NE(t.find(unquoted), std::string::npos) << props << ": " << t;
    gst_message_unref(m);
    gst_object_unref(bus);
    gst_element_set_state(pipe, GST_STATE_NULL);
    gst_object_unref(pipe);
  }
}

// Nothing listens on the port: a warning naming the address and the reason, the stream runs to
// EOS, and every message counts as dropped once flush-timeout passes. The password shows
// nowhere: not in the messages, not in the debug log, and it cannot be read back.
TEST(Publish, RefusedConnectionWarnsRunsOnAndNeverShowsThePassword) {
  const int port = dtt::publish::testing::freeLoopbackPort();
  const std::string secret = "s3cr3t-Pa55";
  static std::string log;  // what the debug log printed, all categories at level LOG
  log.clear();
  auto capture = +[](GstDebugCategory*, GstDebugLevel, const gchar*, const gchar*, gint, GObject*,
                     GstDebugMessage* message, gpointer) {
    if (const gchar* s = gst_debug_message_get(message)) log += s;
  };
  gst_debug_add_log_function(capture, nullptr, nullptr);
  const GstDebugLevel old_level = gst_debug_get_default_threshold();
  gst_debug_set_threshold_for_name("dttpublish", GST_LEVEL_LOG);
  gst_debug_set_threshold_for_name("basetransform", GST_LEVEL_DEBUG);
  GstElement* pipe = launch("videotestsrc num-buffers=10 ! dttpublish name=pub address=127.0.0.1:" +
                            std::to_string(port) + " username=robot password=" + secret +
                            " flush-timeout=300 ! fakesink");
  GstElement* pub = byName(pipe, "pub");
  const PlayResult r = play(pipe, 30);
  gst_debug_remove_log_function(capture);
  gst_debug_unset_threshold_for_name("dttpublish");
  gst_debug_unset_threshold_for_name("basetransform");
  gst_debug_set_default_threshold(old_level);
  ASSERT_EQ(r.error, "");
  ASSERT_FALSE(r.warnings.empty());
  const std::string& w = r.warnings.front();
  EXPECT_NE(w.find("127.0.0.1:" + std::to_string(port)), std::string::npos) << w;
  EXPECT_NE(w.find("refused"), std::string::npos) << w;
  EXPECT_EQ(stat(pub, "sent"), 0u);
  EXPECT_EQ(stat(pub, "dropped"), 10u);
  EXPECT_FALSE(log.empty()) << "the debug log was not captured";
  EXPECT_EQ(log.find(secret), std::string::npos) << "the password is in the debug log";
  for (const auto& t : r.warnings) EXPECT_EQ(t.find(secret), std::string::npos) << t;
  GParamSpec* spec = g_object_class_find_property(G_OBJECT_GET_CLASS(pub), "password");
  ASSERT_NE(spec, nullptr);
  EXPECT_FALSE(spec->flags & G_PARAM_READABLE);
  gst_object_unref(pub);
  gst_object_unref(pipe);
}

TEST(Publish, StopWhileBlockedOnAFullQueueReturns) {
  // No broker and drop-policy=block with a queue of 2: the streaming thread waits for room, and
  // setting the pipeline to NULL must still return.
  const int port = dtt::publish::testing::freeLoopbackPort();
  GstElement* pipe = launch("videotestsrc num-buffers=100 ! dttpublish name=pub address=127.0.0.1:" +
                            std::to_string(port) + " drop-policy=block max-queue=2 ! fakesink");
  GstElement* pub = byName(pipe, "pub");
  ASSERT_NE(gst_element_set_state(pipe, GST_STATE_PLAYING), GST_STATE_CHANGE_FAILURE);
  for (int i = 0; i < 100 && stat(pub, "queued") < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(stat(pub, "queued"), 2u);
  EXPECT_EQ(gst_element_set_state(pipe, GST_STATE_NULL), GST_STATE_CHANGE_SUCCESS);
  EXPECT_EQ(stat(pub, "queued"), 0u);
  EXPECT_EQ(stat(pub, "sent"), 0u);
  EXPECT_GE(stat(pub, "dropped"), 2u);
  gst_object_unref(pub);
  gst_object_unref(pipe);
}

#ifdef DTT_HAVE_KAFKA
// Kafka with nothing listening: a warning naming the address, the stream runs to EOS, every
// message dropped after flush-timeout, and the stop does not wait for the cluster.
TEST(Publish, KafkaBackendWithNoClusterWarnsAndRunsOn) {
  const int port = dtt::publish::testing::freeLoopbackPort();
  GstElement* pipe = launch("videotestsrc num-buffers=5 ! dttpublish name=pub backend=kafka address=127.0.0.1:" +
                            std::to_string(port) + " flush-timeout=300 ! fakesink");  // the default topic
  GstElement* pub = byName(pipe, "pub");
  const PlayResult r = play(pipe, 30);
  ASSERT_EQ(r.error, "");
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("127.0.0.1:" + std::to_string(port)), std::string::npos) << r.warnings.front();
  EXPECT_EQ(stat(pub, "sent"), 0u);
  EXPECT_EQ(stat(pub, "dropped"), 5u);
  gst_object_unref(pub);
  gst_object_unref(pipe);
}

// Kafka: Debian has no Kafka broker, so librdkafka's mock cluster (the Kafka protocol on a
// loopback port, in this process) stands in; a librdkafka consumer reads the messages back.
TEST(Publish, KafkaBackendDeliversEveryFrameInOrder) {
  char err[512];
  rd_kafka_conf_t* conf = rd_kafka_conf_new();
  rd_kafka_t* owner = rd_kafka_new(RD_KAFKA_PRODUCER, conf, err, sizeof err);
  ASSERT_NE(owner, nullptr) << err;
  rd_kafka_mock_cluster_t* cluster = rd_kafka_mock_cluster_new(owner, 1);
  ASSERT_NE(cluster, nullptr);
  const std::string bootstrap = rd_kafka_mock_cluster_bootstraps(cluster);
  ASSERT_EQ(rd_kafka_mock_topic_create(cluster, "dtt.cam3.detections", 1, 1), RD_KAFKA_RESP_ERR_NO_ERROR);
  const int kFrames = 15;
  GstElement* pipe = launch("videotestsrc num-buffers=" + std::to_string(kFrames) +
                            " ! video/x-raw,width=160,height=120 ! dttpublish name=pub backend=kafka address=" +
                            bootstrap + " topic=dtt.%s.detections stream-id=cam3 qos=2 ! fakesink");
  GstElement* pub = byName(pipe, "pub");
  const PlayResult r = play(pipe, 60);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(stat(pub, "sent"), static_cast<guint64>(kFrames));
  EXPECT_EQ(stat(pub, "dropped"), 0u);

  rd_kafka_conf_t* cconf = rd_kafka_conf_new();
  for (const auto& [k, v] : {std::pair<const char*, std::string>{"bootstrap.servers", bootstrap},
                             {"group.id", "dtt-test"}, {"auto.offset.reset", "earliest"}})
    ASSERT_EQ(rd_kafka_conf_set(cconf, k, v.c_str(), err, sizeof err), RD_KAFKA_CONF_OK) << err;
  rd_kafka_t* consumer = rd_kafka_new(RD_KAFKA_CONSUMER, cconf, err, sizeof err);
  ASSERT_NE(consumer, nullptr) << err;
  rd_kafka_poll_set_consumer(consumer);
  rd_kafka_topic_partition_list_t* topics = rd_kafka_topic_partition_list_new(1);
  rd_kafka_topic_partition_list_add(topics, "dtt.cam3.detections", RD_KAFKA_PARTITION_UA);
  ASSERT_EQ(rd_kafka_subscribe(consumer, topics), RD_KAFKA_RESP_ERR_NO_ERROR);
  rd_kafka_topic_partition_list_destroy(topics);
  std::vector<guint64> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (got.size() < static_cast<std::size_t>(kFrames) && std::chrono::steady_clock::now() < end) {
    rd_kafka_message_t* m = rd_kafka_consumer_poll(consumer, 100);
    if (!m) continue;
    if (!m->err) {
      const auto j = nlohmann::json::parse(std::string(static_cast<const char*>(m->payload), m->len));
      EXPECT_EQ(j["stream"], "cam3");
      got.push_back(j["seq"].get<guint64>());
    }
    rd_kafka_message_destroy(m);
  }
  rd_kafka_consumer_close(consumer);
  rd_kafka_destroy(consumer);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(got[i], static_cast<guint64>(i));
  gst_object_unref(pub);
  gst_object_unref(pipe);
  rd_kafka_mock_cluster_destroy(cluster);
  rd_kafka_destroy(owner);
}
#endif
