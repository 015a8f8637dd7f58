// dtt::publish::Publisher without GStreamer, against a real mosquitto: addresses, order and
// counters, the counters' invariant through an outage, Block released by close(), and TLS with
// a password (a CA and a server certificate made with openssl for the test).
#include "dtt/publish/publisher.hpp"
#include "mqtt_testing.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdlib>
#include <thread>

namespace pub = dtt::publish;
using pub::testing::Broker;
using pub::testing::Subscriber;

namespace {

std::string scratch(const std::string& name) {
  const std::string d = std::string(DTT_BUILD_ROOT) + "/tests/publish/scratch/" + name;
  EXPECT_EQ(std::system(("rm -rf '" + d + "' && mkdir -p '" + d + "'").c_str()), 0);
  return d;
}

pub::Settings settingsFor(const Broker& b) {
  pub::Settings s;
  s.host = "127.0.0.1";
  s.port = b.port();
  return s;
}

void expectInvariant(const pub::Counters& c) {
  EXPECT_EQ(c.accepted, c.sent + c.dropped + c.queued)
      << "accepted " << c.accepted << ", sent " << c.sent << ", dropped " << c.dropped << ", queued " << c.queued;
}

}  // namespace

TEST(Address, ParsesHostPortIpv6AndDefaults) {
  EXPECT_EQ(pub::parseAddress("broker.local:8883", 1883).host, "broker.local");
  EXPECT_EQ(pub::parseAddress("broker.local:8883", 1883).port, 8883);
  EXPECT_EQ(pub::parseAddress("10.0.0.7", 1883).port, 1883);
  EXPECT_EQ(pub::parseAddress("[::1]:1884", 1883).host, "::1");
  EXPECT_EQ(pub::parseAddress("[::1]:1884", 1883).port, 1884);
  EXPECT_EQ(pub::parseAddress("[fe80::1]", 9092).port, 9092);
  EXPECT_EQ(pub::parseAddress("h:65535", 1).port, 65535);
}

TEST(Address, RefusesMalformedNamingTheTextAndTheFault) {
  const std::pair<const char*, const char*> bad[] = {
      {"", "empty"},           {"host:", "no port"},        {":1883", "no host"},
      {"host:0", "out of"},    {"host:65536", "out of"},    {"host:12a", "not a number"},
      {"::1:1883", "brackets"}, {"[::1", "unclosed"},       {"[::1]x", "after the ']'"},
      {"a b:1", "character ' '"}, {"host:123456", "not a number"}};
  for (const auto& [text, why] : bad) {
    try {
      pub::parseAddress(text, 1883);
      ADD_FAILURE() << "accepted \"" << text << "\"";
    } catch (const std::invalid_argument& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("\"" + std::string(text) + "\""), std::string::npos) << m;
      EXPECT_NE(m.find(why), std::string::npos) << m;
    }
  }
}

TEST(Publisher, RefusesBadSettingsAndUnknownBackends) {
  pub::Settings s;
  s.qos = 3;
  EXPECT_THROW(pub::makePublisher("mqtt", s), std::invalid_argument);
  s = {};
  s.max_queue = 0;
  EXPECT_THROW(pub::makePublisher("mqtt", s), std::invalid_argument);
  s = {};
  s.max_in_flight = 0;
  EXPECT_THROW(pub::makePublisher("mqtt", s), std::invalid_argument);
  s = {};
  s.tls_ca_file = "/nonexistent/ca.pem";
  try {
    pub::makePublisher("mqtt", s);
    ADD_FAILURE() << "an unreadable CA file was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ca.pem"), std::string::npos) << e.what();
  }
  s = {};
  s.tls_cert_file = "/dev/null";
  EXPECT_THROW(pub::makePublisher("mqtt", s), std::invalid_argument) << "a certificate without its key";
  EXPECT_THROW(pub::makePublisher("amqp", pub::Settings()), std::invalid_argument);
  EXPECT_TRUE(pub::haveBackend("mqtt"));
  EXPECT_FALSE(pub::haveBackend("amqp"));
}

// One message in flight at a time and QoS 2: every message arrives once, in order.
TEST(Publisher, DeliversInOrderOneInFlightAtATime) {
  Broker broker(scratch("order"));
  broker.start();
  Subscriber sub(broker.address(), "order/#", "order-sub");
  ASSERT_TRUE(sub.waitSubscribed(std::chrono::seconds(5)));
  pub::Settings s = settingsFor(broker);
  s.qos = 2;
  s.max_in_flight = 1;
  auto p = pub::makePublisher("mqtt", s);
  const int kN = 300;
  for (int i = 0; i < kN; ++i) p->publish({"order/x", std::to_string(i)});
  ASSERT_TRUE(p->flush(std::chrono::seconds(20)));
  const pub::Counters c = p->counters();
  EXPECT_EQ(c.sent, static_cast<std::uint64_t>(kN));
  EXPECT_EQ(c.dropped, 0u);
  EXPECT_EQ(c.connects, 1u);
  expectInvariant(c);
  ASSERT_TRUE(sub.waitFor(kN, std::chrono::seconds(10)));
  const auto got = sub.messages();
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kN));
  for (int i = 0; i < kN; ++i) EXPECT_EQ(got[i].payload, std::to_string(i));
}

// Sampled while the broker goes away and comes back: accepted == sent + dropped + queued at
// every moment, connection events come as a failure then a connect, and after close() nothing
// is queued.
TEST(Publisher, CountersAddUpThroughAnOutage) {
  Broker broker(scratch("outage"));
  broker.start();
  std::mutex m;
  std::vector<pub::ConnectionEvent> events;
  pub::Settings s = settingsFor(broker);
  s.max_queue = 20;
  s.backoff_min_ms = 50;
  s.backoff_max_ms = 200;
  auto p = pub::makePublisher("mqtt", s, [&](const pub::ConnectionEvent& e) {
    std::lock_guard<std::mutex> lock(m);
    events.push_back(e);
  });
  for (int i = 0; i < 400; ++i) {
    if (i == 100) broker.stop();
    if (i == 250) broker.start();
    p->publish({"outage/x", std::string(200, 'x')});
    expectInvariant(p->counters());
    std::this_thread::sleep_for(std::chrono::milliseconds(3));
  }
  p->flush(std::chrono::seconds(10));
  p->close();
  const pub::Counters c = p->counters();
  expectInvariant(c);
  EXPECT_EQ(c.queued, 0u);
  EXPECT_EQ(c.accepted, 400u);
  EXPECT_GT(c.dropped, 0u) << "150 messages in an outage with a queue of 20";
  EXPECT_GE(c.sent, 200u);  // 100 before, the queue of 20, most of the last 150 (some overflow while reconnecting)
  EXPECT_GE(c.connects, 2u);
  std::lock_guard<std::mutex> lock(m);
  ASSERT_GE(events.size(), 3u);
  EXPECT_TRUE(events.front().connected);
  const auto down = std::find_if(events.begin(), events.end(), [](const auto& e) { return !e.connected; });
  ASSERT_NE(down, events.end());
  EXPECT_NE(down->reason.find(broker.address()), std::string::npos) << down->reason;
  EXPECT_TRUE(std::any_of(down, events.end(), [](const auto& e) { return e.connected; })) << "no reconnect told";
  // A broker that stays away is told once, not once per retry.
  EXPECT_LE(std::count_if(events.begin(), events.end(), [](const auto& e) { return !e.connected; }), 2);
}

TEST(Publisher, CloseReleasesAPublishBlockedOnAFullQueue) {
  pub::Settings s;
  s.host = "127.0.0.1";
  s.port = pub::testing::freeLoopbackPort();  // nobody there
  s.max_queue = 1;
  s.drop_policy = pub::DropPolicy::Block;
  auto p = pub::makePublisher("mqtt", s);
  p->publish({"t", "1"});
  std::atomic<bool> returned{false};
  std::thread t([&] {
    p->publish({"t", "2"});  // waits: the queue is full
    returned = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_FALSE(returned) << "publish() did not wait for room under Block";
  p->close();
  t.join();
  EXPECT_TRUE(returned);
  const pub::Counters c = p->counters();
  EXPECT_EQ(c.accepted, 2u);
  EXPECT_EQ(c.dropped, 2u);
  expectInvariant(c);
}

// A host that never answers (TEST-NET-1, RFC 5737): the publisher keeps trying without holding
// up publish(), and close() ends the connect attempt instead of waiting it out.
TEST(Publisher, CloseDoesNotWaitForAHostThatNeverAnswers) {
  pub::Settings s;
  s.host = "192.0.2.1";
  s.port = 1883;
  s.connect_timeout_ms = 30000;
  std::mutex m;
  std::vector<pub::ConnectionEvent> events;
  auto p = pub::makePublisher("mqtt", s, [&](const pub::ConnectionEvent& e) {
    std::lock_guard<std::mutex> lock(m);
    events.push_back(e);
  });
  for (int i = 0; i < 10; ++i) p->publish({"t", "x"});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  p->close();
  const double close_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(close_s, 3.0) << "close() waited for the connect attempt";
  const pub::Counters c = p->counters();
  EXPECT_EQ(c.sent, 0u);
  EXPECT_EQ(c.dropped, 10u);
  expectInvariant(c);
  std::lock_guard<std::mutex> lock(m);
  for (const auto& e : events) EXPECT_FALSE(e.connected);
}

// TLS with a CA of the test's own and a password file: the right password gets through, a
// wrong one is told as the broker's refusal, and the password is in no event.
TEST(Publisher, TlsWithPasswordConnectsAndAWrongPasswordIsRefused) {
  const std::string d = scratch("tls");
  const std::string ssl =
      "cd '" + d + "' && openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.crt -days 2 "
      "-subj /CN=dtt-test-ca && openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr "
      "-subj /CN=localhost && printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > ext.cnf && "
      "openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key -CAcreateserial -out server.crt -days 2 "
      "-extfile ext.cnf && mosquitto_passwd -c -b passwd robot 'c0rrect-h0rse' && chmod 0644 server.key passwd";
  ASSERT_EQ(std::system(("(" + ssl + ") >'" + d + "/openssl.log' 2>&1").c_str()), 0) << "openssl or mosquitto_passwd failed: see " << d;
  Broker broker(d, 0,
                "cafile " + d + "/ca.crt\ncertfile " + d + "/server.crt\nkeyfile " + d +
                    "/server.key\nallow_anonymous false\npassword_file " + d + "/passwd");
  broker.start();
  Subscriber sub(broker.address(), "tls/#", "tls-sub", d + "/ca.crt", "robot", "c0rrect-h0rse");
  ASSERT_TRUE(sub.waitSubscribed(std::chrono::seconds(5)));
  for (const std::string password : {"c0rrect-h0rse", "wr0ng-pa55"}) {
    std::mutex m;
    std::vector<pub::ConnectionEvent> events;
    pub::Settings s = settingsFor(broker);
    s.tls_ca_file = d + "/ca.crt";
    s.username = "robot";
    s.password = password;
    auto p = pub::makePublisher("mqtt", s, [&](const pub::ConnectionEvent& e) {
      std::lock_guard<std::mutex> lock(m);
      events.push_back(e);
    });
    for (int i = 0; i < 5; ++i) p->publish({"tls/x", password + "-" + std::to_string(i)});
    const bool flushed = p->flush(std::chrono::seconds(3));
    p->close();
    std::lock_guard<std::mutex> lock(m);
    ASSERT_FALSE(events.empty());
    if (password == "c0rrect-h0rse") {
      EXPECT_TRUE(flushed);
      EXPECT_EQ(p->counters().sent, 5u);
      EXPECT_TRUE(events.front().connected) << events.front().reason;
    } else {
      EXPECT_FALSE(flushed);
      EXPECT_EQ(p->counters().sent, 0u);
      EXPECT_EQ(p->counters().dropped, 5u);
      EXPECT_FALSE(events.front().connected);
      EXPECT_NE(events.front().reason.find("refused"), std::string::npos) << events.front().reason;
    }
    for (const auto& e : events) EXPECT_EQ(e.reason.find(password), std::string::npos) << e.reason;
  }
  ASSERT_TRUE(sub.waitFor(5, std::chrono::seconds(5)));
  EXPECT_EQ(sub.messages().front().payload, "c0rrect-h0rse-0");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(sub.count(), 5u) << "a message with the wrong password got through";
}
