// The broker-independent part: queue, drop policy, counters, reconnect with backoff.
#include "dtt/publish/publisher.hpp"

#include "backends.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace dtt::publish {

Endpoint parseAddress(const std::string& address, int default_port) {
  auto bad = [&](const std::string& why) {
    return std::invalid_argument("address \"" + address + "\": " + why + " (expected HOST:PORT)");
  };
  if (address.empty()) throw bad("empty");
  Endpoint e;
  std::string port;
  if (address[0] == '[') {  // [IPv6]:PORT
    const auto close = address.find(']');
    if (close == std::string::npos || close == 1) throw bad("unclosed or empty [IPv6] host");
    e.host = address.substr(1, close - 1);
    if (close + 1 < address.size()) {
      if (address[close + 1] != ':') throw bad("text after the ']'");
      port = address.substr(close + 2);
      if (port.empty()) throw bad("no port after ':'");
    }
  } else {
    const auto colon = address.rfind(':');
    if (colon != std::string::npos && address.find(':') != colon) throw bad("IPv6 hosts go in brackets");
    e.host = address.substr(0, colon);
    if (colon != std::string::npos) {
      port = address.substr(colon + 1);
      if (port.empty()) throw bad("no port after ':'");
    }
  }
  if (e.host.empty()) throw bad("no host");
  for (char c : e.host)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_' || c == ':'))
      throw bad(std::string("character '") + c + "' in the host");
  if (port.empty()) {
    e.port = default_port;
  } else {
    if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) throw bad("port is not a number");
    e.port = std::stoi(port);
    if (e.port < 1 || e.port > 65535) throw bad("port out of 1-65535");
  }
  return e;
}

Publisher::Publisher(Settings settings, ConnectionCallback on_change)
    : settings_(std::move(settings)), on_change_(std::move(on_change)) {
  if (settings_.max_queue < 1) throw std::invalid_argument("max-queue must be at least 1");
  if (settings_.max_in_flight < 1) throw std::invalid_argument("max-in-flight must be at least 1");
  if (settings_.qos < 0 || settings_.qos > 2) throw std::invalid_argument("qos must be 0, 1 or 2");
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw std::system_error(errno, std::generic_category(), "eventfd");
}

Publisher::~Publisher() {
  join();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void Publisher::start() { thread_ = std::thread([this] { run(); }); }

void Publisher::join() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  room_.notify_all();
  stopping_cv_.notify_all();
  wake();
  if (thread_.joinable()) thread_.join();
}

void Publisher::wake() {
  const std::uint64_t one = 1;
  // A full counter already wakes the thread: nothing to do if the write fails.
  if (::write(wake_fd_, &one, sizeof one) < 0) return;
}

void Publisher::drainWake() {
  std::uint64_t n = 0;
  if (::read(wake_fd_, &n, sizeof n) < 0) return;  // EAGAIN: nothing was pending
}

void Publisher::publish(Message message) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (settings_.drop_policy == DropPolicy::Block)
      room_.wait(lock, [&] { return stopping_ || queue_.size() < settings_.max_queue; });
    ++counters_.accepted;
    if (stopping_) {
      ++counters_.dropped;
      return;
    }
    if (queue_.size() >= settings_.max_queue) {
      queue_.pop_front();
      ++counters_.dropped;
    }
    queue_.push_back(std::move(message));
  }
  wake();
}

bool Publisher::flush(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  return room_.wait_for(lock, timeout, [&] { return stopping_ || (queue_.empty() && in_flight_ == 0); }) &&
         queue_.empty() && in_flight_ == 0;
}

void Publisher::close() {
  join();
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.dropped += queue_.size() + in_flight_;
  queue_.clear();
  in_flight_ = 0;
  counters_.connected = false;
}

Counters Publisher::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Counters c = counters_;
  c.queued = queue_.size() + in_flight_;
  return c;
}

bool Publisher::stopRequested() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopping_;
}

std::uint64_t Publisher::inFlight() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_flight_;
}

void Publisher::acknowledged(std::uint64_t n) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n = std::min(n, in_flight_);
    in_flight_ -= n;
    counters_.sent += n;
  }
  room_.notify_all();
}

void Publisher::refusedInFlight(std::uint64_t n) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n = std::min(n, in_flight_);
    in_flight_ -= n;
    counters_.dropped += n;
  }
  room_.notify_all();
}

void Publisher::setConnected(bool connected, const std::string& reason) {
  bool tell = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (connected) ++counters_.connects;
    // Every connect is told; of the failures only the first in a row, so that a broker that
    // stays away gives one warning, not one per retry.
    tell = connected || !told_down_;
    told_down_ = !connected;
    counters_.connected = connected;
  }
  if (tell && on_change_) on_change_({connected, reason});
}

bool Publisher::waitStopping(std::chrono::milliseconds delay) {
  std::unique_lock<std::mutex> lock(mutex_);
  return stopping_cv_.wait_for(lock, delay, [&] { return stopping_; });
}

void Publisher::run() {
  auto backoff = std::chrono::milliseconds(std::max(1, settings_.backoff_min_ms));
  const auto backoff_max = std::chrono::milliseconds(std::max(settings_.backoff_min_ms, settings_.backoff_max_ms));
  bool connected = false;
  std::string error;
  while (!stopRequested()) {
    if (!connected) {
      error.clear();
      if (!connect(error)) {
        setConnected(false, error);
        if (waitStopping(backoff)) break;
        backoff = std::min(backoff * 2, backoff_max);
        continue;
      }
      connected = true;
      backoff = std::chrono::milliseconds(std::max(1, settings_.backoff_min_ms));
      setConnected(true, "");
    }
    // Feed the library up to the in-flight bound, oldest first.
    for (;;) {
      Message m;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stopping_ || queue_.empty() || in_flight_ >= static_cast<std::uint64_t>(settings_.max_in_flight)) break;
        m = std::move(queue_.front());
        queue_.pop_front();
        ++in_flight_;
      }
      room_.notify_all();
      bool refused = false;
      error.clear();
      if (send(m, refused, error)) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      --in_flight_;
      if (refused) {
        ++counters_.dropped;
        continue;
      }
      queue_.push_front(std::move(m));
      connected = false;
      break;
    }
    if (connected) connected = service(100, error);
    if (!connected) {
      const std::uint64_t lost = lostInFlight();
      if (lost) refusedInFlight(lost);
      disconnect();
      setConnected(false, error.empty() ? "connection lost" : error);
    }
  }
  if (connected) {
    service(0, error);  // writes what is pending before the polite goodbye
    disconnect();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.connected = false;  // closing is no event to warn of
}

bool haveBackend(const std::string& backend) {
  if (backend == "mqtt") return true;
#ifdef DTT_HAVE_KAFKA
  if (backend == "kafka") return true;
#endif
  return false;
}

std::unique_ptr<Publisher> makePublisher(const std::string& backend, const Settings& settings,
                                         ConnectionCallback on_change) {
  if (backend == "mqtt") return detail::makeMqtt(settings, std::move(on_change));
  if (backend == "kafka") {
#ifdef DTT_HAVE_KAFKA
    return detail::makeKafka(settings, std::move(on_change));
#else
    throw std::invalid_argument("backend \"kafka\": this build has no librdkafka (install librdkafka-dev and rebuild)");
#endif
  }
  throw std::invalid_argument("backend \"" + backend + "\": not one of mqtt, kafka");
}

}  // namespace dtt::publish
