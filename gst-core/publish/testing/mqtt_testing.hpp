// Test and benchmark support: a real mosquitto broker on a loopback port of its own, and a
// subscriber that records what arrives. Not installed.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

struct mosquitto;
struct mosquitto_message;

namespace dtt::publish::testing {

// A free TCP port on 127.0.0.1 (bound and released: good for a broker started right after).
int freeLoopbackPort();

// mosquitto's path ("" when it is not installed).
std::string mosquittoPath();

// A mosquitto broker listening on 127.0.0.1:port() only, with persistence in `dir`, so that a
// restart keeps the sessions and messages of clients with clean_session=false.
class Broker {
 public:
  // port 0: a free one. `listener_options` go right after the listener line (TLS files,
  // password_file, allow_anonymous false, ...).
  explicit Broker(const std::string& dir, int port = 0, std::string listener_options = "");
  ~Broker();
  Broker(const Broker&) = delete;
  Broker& operator=(const Broker&) = delete;
  // Starts it and waits until it accepts connections; throws std::runtime_error (with its log)
  // when it does not within 5 s.
  void start();
  // SIGTERM (mosquitto saves its state) and wait; a no-op when not running.
  void stop();
  bool running() const { return pid_ > 0; }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

 private:
  std::string dir_;
  int port_ = 0;
  std::string options_;
  pid_t pid_ = -1;
};

struct Received {
  std::string topic;
  std::string payload;
  std::int64_t at_ns = 0;  // wall clock when it arrived
};

// A QoS 1 subscriber with a persistent session (clean_session=false), reconnecting by itself.
// With `ca_file` it connects with TLS; with `username`, with that user and password.
class Subscriber {
 public:
  Subscriber(const std::string& address, const std::string& topic_filter, const std::string& client_id,
             const std::string& ca_file = "", const std::string& username = "", const std::string& password = "");
  ~Subscriber();
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;
  // Waits until subscribed (true) or `timeout` passed.
  bool waitSubscribed(std::chrono::milliseconds timeout);
  // Waits until at least `n` messages arrived (true) or `timeout` passed.
  bool waitFor(std::size_t n, std::chrono::milliseconds timeout);
  std::vector<Received> messages() const;
  std::size_t count() const;

 private:
  static void onConnect(mosquitto*, void* self, int rc);
  static void onSubscribe(mosquitto*, void* self, int, int, const int*);
  static void onMessage(mosquitto*, void* self, const ::mosquitto_message* m);
  std::string filter_;
  mosquitto* mosq_ = nullptr;
  mutable std::mutex mutex_;
  std::vector<Received> got_;
  bool subscribed_ = false;
};

}  // namespace dtt::publish::testing
