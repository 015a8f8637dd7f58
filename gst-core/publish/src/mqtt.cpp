// MQTT through libmosquitto, driven from the publisher's thread with the library's external-loop
// calls (loop_read, loop_write, loop_misc), so that one poll() also waits on the wake fd.
#include "backends.hpp"

#include <mosquitto.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <functional>
#include <stdexcept>

namespace dtt::publish::detail {

std::string defaultClientId() {
  static std::atomic<unsigned> n{0};
  return "gst-dtt-" + std::to_string(::getpid()) + "-" + std::to_string(n++);
}

namespace {

std::string mosqError(int rc) { return rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc); }

void checkReadable(const std::string& what, const std::string& path) {
  if (path.empty()) return;
  std::ifstream f(path);
  if (!f) throw std::invalid_argument(what + " \"" + path + "\": cannot be read");
}

// A TCP connect to the broker with a deadline, in slices so that `stop` can end it: libmosquitto's
// own connect blocks for as long as the kernel tries (minutes for a host that does not answer).
// The name lookup itself blocks (getaddrinfo).
bool reachable(const std::string& host, int port, int timeout_ms, const std::function<bool()>& stop,
               std::string& error) {
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const int gai = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (gai != 0) {
    error = std::string("cannot resolve the host: ") + ::gai_strerror(gai);
    return false;
  }
  error = "no address";
  bool ok = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (addrinfo* a = res; a && !ok && !stop(); a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc != 0 && errno == EINPROGRESS) {
      rc = -1;
      while (!stop() && std::chrono::steady_clock::now() < deadline) {
        pollfd p{fd, POLLOUT, 0};
        if (::poll(&p, 1, 50) > 0) {
          int err = 0;
          socklen_t len = sizeof err;
          ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
          errno = err;
          rc = err == 0 ? 0 : -1;
          break;
        }
        errno = ETIMEDOUT;
      }
    }
    if (rc == 0) ok = true;
    else error = errno == ETIMEDOUT ? "no answer within " + std::to_string(timeout_ms) + " ms" : std::strerror(errno);
    ::close(fd);
  }
  ::freeaddrinfo(res);
  return ok;
}

struct LibInit {
  LibInit() { mosquitto_lib_init(); }
};

class Mqtt final : public Publisher {
 public:
  Mqtt(const Settings& s, ConnectionCallback cb) : Publisher(s, std::move(cb)) {
    static LibInit init;  // once per process; never cleaned up, as other users may share it
    const bool tls = s.tls || !s.tls_ca_file.empty() || !s.tls_cert_file.empty() || !s.tls_key_file.empty();
    if (tls) {  // before mosquitto_new, so that a throw leaves nothing behind
      checkReadable("tls-ca-file", s.tls_ca_file);
      checkReadable("tls-cert-file", s.tls_cert_file);
      checkReadable("tls-key-file", s.tls_key_file);
      if (s.tls_cert_file.empty() != s.tls_key_file.empty())
        throw std::invalid_argument("tls-cert-file and tls-key-file go together (a client certificate needs its key)");
    }
    const std::string id = s.client_id.empty() ? defaultClientId() : s.client_id;
    mosq_ = mosquitto_new(id.c_str(), true, this);
    if (!mosq_) throw std::runtime_error(std::string("mosquitto_new: ") + std::strerror(errno));
    mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
    mosquitto_max_inflight_messages_set(mosq_, static_cast<unsigned>(s.max_in_flight));
    mosquitto_connect_callback_set(mosq_, [](mosquitto*, void* self, int rc) { static_cast<Mqtt*>(self)->connack_ = rc; });
    mosquitto_disconnect_callback_set(mosq_, [](mosquitto*, void* self, int) { static_cast<Mqtt*>(self)->lost_ = true; });
    mosquitto_publish_callback_set(mosq_, [](mosquitto*, void* self, int) { static_cast<Mqtt*>(self)->acknowledged(1); });
    int rc = MOSQ_ERR_SUCCESS;
    if (!s.username.empty() || !s.password.empty()) {
      rc = mosquitto_username_pw_set(mosq_, s.username.c_str(), s.password.empty() ? nullptr : s.password.c_str());
      if (rc != MOSQ_ERR_SUCCESS) fail("username/password: " + mosqError(rc));
    }
    if (tls) {
      auto opt = [](const std::string& v) { return v.empty() ? nullptr : v.c_str(); };
      // Without a CA file the system's certificate folder verifies the broker.
      rc = mosquitto_tls_set(mosq_, opt(s.tls_ca_file), s.tls_ca_file.empty() ? "/etc/ssl/certs" : nullptr,
                             opt(s.tls_cert_file), opt(s.tls_key_file), nullptr);
      if (rc != MOSQ_ERR_SUCCESS) fail("TLS settings: " + mosqError(rc));
      if (s.tls_insecure) mosquitto_tls_insecure_set(mosq_, true);
    }
    start();
  }

  ~Mqtt() override {
    join();
    mosquitto_destroy(mosq_);
  }

 private:
  [[noreturn]] void fail(const std::string& why) {
    mosquitto_destroy(mosq_);
    mosq_ = nullptr;
    throw std::invalid_argument(why);
  }

  std::string where() const { return settings().host + ":" + std::to_string(settings().port); }

  bool connect(std::string& error) override {
    connack_ = -1;
    lost_ = false;
    if (!reachable(settings().host, settings().port, settings().connect_timeout_ms, [this] { return stopRequested(); },
                   error)) {
      error = "cannot connect to " + where() + ": " + error;
      return false;
    }
    const int rc = first_ ? mosquitto_connect(mosq_, settings().host.c_str(), settings().port, settings().keepalive_s)
                          : mosquitto_reconnect(mosq_);
    if (rc != MOSQ_ERR_SUCCESS) {
      error = "cannot connect to " + where() + ": " + mosqError(rc);
      return false;
    }
    first_ = false;  // from now on reconnect, which keeps the unacknowledged messages to resend
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(settings().connect_timeout_ms);
    while (connack_ < 0 && !stopRequested()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) {
        error = "no answer from " + where() + " within " + std::to_string(settings().connect_timeout_ms) + " ms";
        return false;
      }
      std::string e;
      if (!io(static_cast<int>(std::min<long>(left.count(), 50)), false, e)) {
        error = "connection to " + where() + " closed before the broker answered" + (e.empty() ? "" : ": " + e);
        return false;
      }
    }
    if (connack_ < 0) {
      error = "closed while connecting";
      return false;
    }
    if (connack_ != 0) {
      error = "broker at " + where() + " refused the connection: " + mosquitto_connack_string(connack_);
      return false;
    }
    return true;
  }

  bool send(const Message& m, bool& refused, std::string& error) override {
    const int rc = mosquitto_publish(mosq_, nullptr, m.topic.c_str(), static_cast<int>(m.payload.size()),
                                     m.payload.data(), settings().qos, false);
    if (rc == MOSQ_ERR_SUCCESS) return true;
    error = "publish to \"" + m.topic + "\": " + mosqError(rc);
    refused = rc != MOSQ_ERR_NO_CONN && rc != MOSQ_ERR_CONN_LOST && rc != MOSQ_ERR_ERRNO;
    return false;
  }

  bool service(int timeout_ms, std::string& error) override { return io(timeout_ms, true, error) && !lost_; }

  // One round of network I/O: waits for the socket (or the wake fd) for up to `timeout_ms`.
  bool io(int timeout_ms, bool wakeable, std::string& error) {
    const int sock = mosquitto_socket(mosq_);
    if (sock < 0) {
      error = "not connected";
      return false;
    }
    pollfd fds[2] = {{sock, static_cast<short>(POLLIN | (mosquitto_want_write(mosq_) ? POLLOUT : 0)), 0},
                     {wakeFd(), POLLIN, 0}};
    const int n = ::poll(fds, wakeable ? 2 : 1, timeout_ms);
    if (n < 0 && errno != EINTR) {
      error = std::string("poll: ") + std::strerror(errno);
      return false;
    }
    if (wakeable && (fds[1].revents & POLLIN)) drainWake();
    int rc = MOSQ_ERR_SUCCESS;
    if (fds[0].revents & (POLLIN | POLLERR | POLLHUP)) rc = mosquitto_loop_read(mosq_, 1);
    if (rc == MOSQ_ERR_SUCCESS && mosquitto_want_write(mosq_)) rc = mosquitto_loop_write(mosq_, 1);
    if (rc == MOSQ_ERR_SUCCESS) rc = mosquitto_loop_misc(mosq_);
    if (rc != MOSQ_ERR_SUCCESS) {
      error = "connection to " + where() + " lost: " + mosqError(rc);
      lost_ = true;
      return false;
    }
    return true;
  }

  // QoS 0 messages not yet written die with the connection; QoS 1 and 2 ones are resent by
  // mosquitto_reconnect.
  std::uint64_t lostInFlight() override { return settings().qos == 0 ? inFlight() : 0; }

  void disconnect() override {
    if (!lost_) {
      mosquitto_disconnect(mosq_);
      mosquitto_loop_write(mosq_, 1);
    }
  }

  mosquitto* mosq_ = nullptr;
  bool first_ = true;
  int connack_ = -1;  // set by the connect callback, in this thread
  bool lost_ = false;
};

}  // namespace

std::unique_ptr<Publisher> makeMqtt(const Settings& settings, ConnectionCallback on_change) {
  return std::make_unique<Mqtt>(settings, std::move(on_change));
}

}  // namespace dtt::publish::detail
