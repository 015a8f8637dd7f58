// Kafka through librdkafka. librdkafka keeps its own connections and retries; this backend
// bounds what it is given (max_in_flight), learns of a lost cluster from the error callback and
// of a reachable one from a metadata request.
#include "backends.hpp"

#include <librdkafka/rdkafka.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <stdexcept>

namespace dtt::publish::detail {
namespace {

class Kafka final : public Publisher {
 public:
  Kafka(const Settings& s, ConnectionCallback cb) : Publisher(s, std::move(cb)) {
    rd_kafka_conf_t* conf = rd_kafka_conf_new();
    auto set = [&](const char* key, const std::string& value, bool secret = false) {
      char err[512];
      if (rd_kafka_conf_set(conf, key, value.c_str(), err, sizeof err) != RD_KAFKA_CONF_OK) {
        rd_kafka_conf_destroy(conf);
        throw std::invalid_argument(std::string("Kafka setting ") + key + (secret ? "" : " = \"" + value + "\"") +
                                    ": " + err);
      }
    };
    for (const auto& [what, path] : {std::pair<const char*, std::string>{"tls-ca-file", s.tls_ca_file},
                                     {"tls-cert-file", s.tls_cert_file}, {"tls-key-file", s.tls_key_file}})
      if (!path.empty() && !std::ifstream(path)) {
        rd_kafka_conf_destroy(conf);
        throw std::invalid_argument(std::string(what) + " \"" + path + "\": cannot be read");
      }
    const bool tls = s.tls || !s.tls_ca_file.empty() || !s.tls_cert_file.empty() || !s.tls_key_file.empty();
    set("bootstrap.servers", s.host + ":" + std::to_string(s.port));
    set("client.id", s.client_id.empty() ? defaultClientId() : s.client_id);
    set("acks", s.qos == 0 ? "0" : s.qos == 1 ? "1" : "all");
    set("message.timeout.ms", "0");  // no expiry: the publisher's queue and drop policy bound the waiting
    set("linger.ms", "5");           // a frame's record goes out within a frame time
    set("reconnect.backoff.ms", std::to_string(s.backoff_min_ms));
    set("reconnect.backoff.max.ms", std::to_string(s.backoff_max_ms));
    set("socket.connection.setup.timeout.ms", std::to_string(std::max(1000, s.connect_timeout_ms)));
    if (!s.username.empty()) {
      set("security.protocol", tls ? "SASL_SSL" : "SASL_PLAINTEXT");
      set("sasl.mechanisms", "PLAIN");
      set("sasl.username", s.username);
      set("sasl.password", s.password, true);
    } else if (tls) {
      set("security.protocol", "SSL");
    }
    if (!s.tls_ca_file.empty()) set("ssl.ca.location", s.tls_ca_file);
    if (!s.tls_cert_file.empty()) set("ssl.certificate.location", s.tls_cert_file);
    if (!s.tls_key_file.empty()) set("ssl.key.location", s.tls_key_file);
    if (s.tls_insecure) set("enable.ssl.certificate.verification", "false");
    rd_kafka_conf_set_opaque(conf, this);
    rd_kafka_conf_set_dr_msg_cb(conf, [](rd_kafka_t*, const rd_kafka_message_t* m, void* self) {
      auto* k = static_cast<Kafka*>(self);
      if (m->err) k->refusedInFlight(1);  // with no expiry only a permanent error ends here
      else k->acknowledged(1);
    });
    rd_kafka_conf_set_error_cb(conf, [](rd_kafka_t*, int err, const char* reason, void* self) {
      auto* k = static_cast<Kafka*>(self);
      if (err == RD_KAFKA_RESP_ERR__ALL_BROKERS_DOWN || err == RD_KAFKA_RESP_ERR__FATAL) {
        k->down_ = true;
        k->reason_ = reason;
      }
    });
    char err[512];
    rk_ = rd_kafka_new(RD_KAFKA_PRODUCER, conf, err, sizeof err);  // owns conf on success only
    if (!rk_) {
      rd_kafka_conf_destroy(conf);
      throw std::invalid_argument(std::string("Kafka producer: ") + err);
    }
    start();
  }

  ~Kafka() override {
    join();
    // What is left was counted as dropped by close(): purge it rather than wait for a broker.
    rd_kafka_purge(rk_, RD_KAFKA_PURGE_F_QUEUE | RD_KAFKA_PURGE_F_INFLIGHT);
    rd_kafka_poll(rk_, 0);
    rd_kafka_destroy(rk_);
  }

 private:
  std::string where() const { return settings().host + ":" + std::to_string(settings().port); }

  bool connect(std::string& error) override {
    down_ = false;
    const struct rd_kafka_metadata* md = nullptr;
    // In slices, so that close() does not wait out a cluster that does not answer.
    rd_kafka_resp_err_t rc = RD_KAFKA_RESP_ERR__TIMED_OUT;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(settings().connect_timeout_ms);
    while (rc == RD_KAFKA_RESP_ERR__TIMED_OUT && !stopRequested() && std::chrono::steady_clock::now() < deadline)
      rc = rd_kafka_metadata(rk_, 0, nullptr, &md, 200);
    if (rc != RD_KAFKA_RESP_ERR_NO_ERROR) {
      error = "cannot reach Kafka at " + where() + ": " + rd_kafka_err2str(rc);
      return false;
    }
    rd_kafka_metadata_destroy(md);
    return true;
  }

  bool send(const Message& m, bool& refused, std::string& error) override {
    const rd_kafka_resp_err_t rc = rd_kafka_producev(
        rk_, RD_KAFKA_V_TOPIC(m.topic.c_str()), RD_KAFKA_V_VALUE(const_cast<char*>(m.payload.data()), m.payload.size()),
        RD_KAFKA_V_MSGFLAGS(RD_KAFKA_MSG_F_COPY), RD_KAFKA_V_END);
    if (rc == RD_KAFKA_RESP_ERR_NO_ERROR) return true;
    error = "produce to \"" + m.topic + "\": " + rd_kafka_err2str(rc);
    refused = rc != RD_KAFKA_RESP_ERR__QUEUE_FULL;
    return false;
  }

  bool service(int timeout_ms, std::string& error) override {
    rd_kafka_poll(rk_, 0);
    // librdkafka's callbacks come only from rd_kafka_poll: wait in slices short against linger.ms.
    pollfd fd{wakeFd(), POLLIN, 0};
    if (::poll(&fd, 1, std::min(timeout_ms, 10)) > 0) drainWake();
    rd_kafka_poll(rk_, 0);
    if (down_) {
      error = "Kafka at " + where() + " lost: " + reason_;
      return false;
    }
    return true;
  }

  // librdkafka resends what it holds after a reconnect (no expiry is set).
  std::uint64_t lostInFlight() override { return 0; }

  void disconnect() override {
    if (!down_) rd_kafka_flush(rk_, 1000);
  }

  rd_kafka_t* rk_ = nullptr;
  std::atomic<bool> down_{false};
  std::string reason_;  // written by the error callback, which runs inside rd_kafka_poll here
};

}  // namespace

std::unique_ptr<Publisher> makeKafka(const Settings& settings, ConnectionCallback on_change) {
  return std::make_unique<Kafka>(settings, std::move(on_change));
}

}  // namespace dtt::publish::detail
