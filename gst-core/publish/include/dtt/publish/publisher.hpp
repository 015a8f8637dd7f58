// Publishing detection records to a message broker (MQTT through libmosquitto, Kafka through
// librdkafka) from a bounded queue, so that a slow or absent broker never holds up the caller.
// Plain C++ with no GStreamer in it: dttpublish wraps it, and bench/fleet drives a hundred.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace dtt::publish {

// What publish() does when the queue is full.
enum class DropPolicy {
  Block,       // waits for room (the caller stalls: choose it only where every record matters)
  DropOldest,  // drops the oldest waiting message and takes the new one
};

struct Endpoint {
  std::string host;
  int port = 0;
};

// "HOST:PORT", "[IPV6]:PORT", or "HOST" (then `default_port`). Throws std::invalid_argument,
// naming the text and what is wrong with it.
Endpoint parseAddress(const std::string& address, int default_port);

struct Settings {
  std::string host = "localhost";
  int port = 1883;
  std::string client_id;          // empty: "gst-dtt-<pid>-<n>"
  int qos = 1;                    // MQTT 0, 1 or 2; Kafka: 0 = acks=0, 1 = acks=1, 2 = acks=all
  std::size_t max_queue = 1000;   // messages waiting for the broker, in flight not counted
  int max_in_flight = 20;         // handed to the library and not yet acknowledged
  DropPolicy drop_policy = DropPolicy::DropOldest;
  std::string username, password;  // password never logged nor copied into messages
  bool tls = false;               // implied by any tls_* file
  std::string tls_ca_file, tls_cert_file, tls_key_file;
  bool tls_insecure = false;      // skip the host name check (test brokers only)
  int keepalive_s = 30;
  int backoff_min_ms = 250;       // reconnect delays: doubling from min to max
  int backoff_max_ms = 8000;
  int connect_timeout_ms = 5000;  // for the broker's answer to a connect
};

// Every message publish() took is exactly one of sent, dropped or queued:
// accepted == sent + dropped + queued, at any moment.
struct Counters {
  std::uint64_t accepted = 0;
  std::uint64_t sent = 0;     // acknowledged by the broker (QoS 0: written to the socket)
  std::uint64_t dropped = 0;  // by the drop policy, lost with a connection (QoS 0), refused, or left at close
  std::uint64_t queued = 0;   // waiting or in flight now
  std::uint64_t connects = 0; // successful connections, the first included
  bool connected = false;
};

// A change of the connection, told from the publisher's own thread. `reason` says why a
// connection failed or ended, or is empty on connect; it never holds a secret.
struct ConnectionEvent {
  bool connected = false;
  std::string reason;
};
using ConnectionCallback = std::function<void(const ConnectionEvent&)>;

struct Message {
  std::string topic;
  std::string payload;
};

// One connection to one broker, with a thread of its own that connects, reconnects with
// backoff and feeds the library at most max_in_flight messages at a time.
class Publisher {
 public:
  virtual ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Queues a message. Under DropOldest it never waits; under Block it waits for room while
  // the publisher runs.
  void publish(Message message);
  // Waits until nothing is queued or in flight; false after `timeout` with messages left.
  bool flush(std::chrono::milliseconds timeout);
  // Stops the thread and disconnects; what is still queued or in flight counts as dropped.
  void close();
  Counters counters() const;
  const Settings& settings() const { return settings_; }

 protected:
  Publisher(Settings settings, ConnectionCallback on_change);
  // Starts the thread; the last line of a backend's constructor.
  void start();
  // Stops the thread; the first line of a backend's destructor.
  void join();

  // The backend, all called from the publisher's thread:
  // connects and waits for the broker's answer; false with the reason otherwise.
  virtual bool connect(std::string& error) = 0;
  // hands one message to the library (in flight from now on); false when the connection is
  // gone (the message goes back to the queue) or with `refused` set when the broker or the
  // library will never take it (dropped).
  virtual bool send(const Message& message, bool& refused, std::string& error) = 0;
  // runs the network for up to `timeout_ms`, returning early when wake_fd() is readable;
  // false when the connection is lost.
  virtual bool service(int timeout_ms, std::string& error) = 0;
  // after a lost connection: how many in-flight messages the library will not resend.
  virtual std::uint64_t lostInFlight() = 0;
  virtual void disconnect() = 0;

  // For the backends' callbacks: `n` in-flight messages acknowledged, or refused.
  void acknowledged(std::uint64_t n);
  void refusedInFlight(std::uint64_t n);
  int wakeFd() const { return wake_fd_; }
  // close() was called: a backend's long waits (connecting) end early.
  bool stopRequested() const;
  void drainWake();
  std::uint64_t inFlight() const;

 private:
  void run();
  void setConnected(bool connected, const std::string& reason);
  void wake();
  bool waitStopping(std::chrono::milliseconds delay);

  const Settings settings_;
  ConnectionCallback on_change_;
  mutable std::mutex mutex_;
  std::condition_variable room_;     // publish() under Block; flush()
  std::condition_variable stopping_cv_;
  std::deque<Message> queue_;
  std::uint64_t in_flight_ = 0;
  Counters counters_;
  bool stopping_ = false;
  bool told_down_ = false;           // the last event told was a failure
  int wake_fd_ = -1;
  std::thread thread_;
};

// The backends this build has: "mqtt" and, with librdkafka, "kafka".
bool haveBackend(const std::string& backend);
// A running publisher for `backend`. Throws std::invalid_argument for a bad setting or a
// backend this build lacks (the message says which).
std::unique_ptr<Publisher> makePublisher(const std::string& backend, const Settings& settings,
                                         ConnectionCallback on_change = {});

}  // namespace dtt::publish
