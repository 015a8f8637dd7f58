#include "mqtt_testing.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace dtt::publish::testing {

namespace {

std::int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool canConnect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

struct LibInit {
  LibInit() { mosquitto_lib_init(); }
};

}  // namespace

int freeLoopbackPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(fd);
    throw std::runtime_error(std::string("bind: ") + std::strerror(errno));
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

std::string mosquittoPath() {
  for (const char* p : {"/usr/sbin/mosquitto", "/usr/local/sbin/mosquitto", "/usr/bin/mosquitto"})
    if (::access(p, X_OK) == 0) return p;
  return "";
}

Broker::Broker(const std::string& dir, int port, std::string listener_options)
    : dir_(dir), port_(port ? port : freeLoopbackPort()), options_(std::move(listener_options)) {}

Broker::~Broker() { stop(); }

void Broker::start() {
  if (pid_ > 0) return;
  const std::string exe = mosquittoPath();
  if (exe.empty()) throw std::runtime_error("mosquitto is not installed (Debian package mosquitto)");
  const std::string conf = dir_ + "/mosquitto.conf", log = dir_ + "/mosquitto.log";
  {
    std::ofstream f(conf);
    // As root, mosquitto changes to its own user unless told to stay: it could not write the
    // persistence file here then.
    const passwd* pw = ::getpwuid(::getuid());
    if (pw) f << "user " << pw->pw_name << "\n";
    f << "per_listener_settings true\nlistener " << port_ << " 127.0.0.1\n"
      << (options_.empty() ? "allow_anonymous true\n" : options_ + "\n") << "persistence true\npersistence_location "
      << dir_ << "/\nmax_queued_messages 100000\nlog_dest stderr\n";
    if (!f) throw std::runtime_error("cannot write " + conf);
  }
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid_ == 0) {
    // The child: its output to the log file; nothing of the parent's C++ state is touched.
    // It dies with the test (no broker left behind by a crash) and keeps none of its files
    // (a pipe held open would keep a reader waiting).
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ::close_range(3, ~0u, 0);
    ::execl(exe.c_str(), exe.c_str(), "-c", conf.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 500; ++i) {
    if (canConnect(port_)) return;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stop();
  std::ifstream f(log);
  std::stringstream text;
  text << f.rdbuf();
  throw std::runtime_error("mosquitto did not start on port " + std::to_string(port_) + ": " + text.str());
}

void Broker::stop() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
}

Subscriber::Subscriber(const std::string& address, const std::string& topic_filter, const std::string& client_id,
                       const std::string& ca_file, const std::string& username, const std::string& password)
    : filter_(topic_filter) {
  static LibInit init;
  const auto colon = address.rfind(':');
  const std::string host = address.substr(0, colon);
  const int port = std::stoi(address.substr(colon + 1));
  mosq_ = mosquitto_new(client_id.c_str(), false, this);
  if (!mosq_) throw std::runtime_error("mosquitto_new failed");
  mosquitto_connect_callback_set(mosq_, onConnect);
  mosquitto_subscribe_callback_set(mosq_, onSubscribe);
  mosquitto_message_callback_set(mosq_, onMessage);
  mosquitto_reconnect_delay_set(mosq_, 1, 2, false);
  int rc = MOSQ_ERR_SUCCESS;
  if (!ca_file.empty()) rc = mosquitto_tls_set(mosq_, ca_file.c_str(), nullptr, nullptr, nullptr, nullptr);
  if (rc == MOSQ_ERR_SUCCESS && !username.empty())
    rc = mosquitto_username_pw_set(mosq_, username.c_str(), password.c_str());
  if (rc == MOSQ_ERR_SUCCESS) rc = mosquitto_connect(mosq_, host.c_str(), port, 10);
  if (rc == MOSQ_ERR_SUCCESS) rc = mosquitto_loop_start(mosq_);
  if (rc != MOSQ_ERR_SUCCESS) {
    mosquitto_destroy(mosq_);
    throw std::runtime_error("subscriber cannot connect to " + address + ": " + mosquitto_strerror(rc));
  }
}

Subscriber::~Subscriber() {
  // Not a forced stop: that cancels the loop thread wherever it is, perhaps holding one of
  // libmosquitto's mutexes (ThreadSanitizer: destroy of a locked mutex). After the disconnect the
  // loop returns by itself, within a reconnect delay (2 s) when the broker is gone.
  mosquitto_disconnect(mosq_);
  mosquitto_loop_stop(mosq_, false);
  mosquitto_destroy(mosq_);
}

void Subscriber::onConnect(mosquitto* m, void* self, int rc) {
  if (rc == 0) mosquitto_subscribe(m, nullptr, static_cast<Subscriber*>(self)->filter_.c_str(), 1);
}

void Subscriber::onSubscribe(mosquitto*, void* self, int, int, const int*) {
  auto* s = static_cast<Subscriber*>(self);
  std::lock_guard<std::mutex> lock(s->mutex_);
  s->subscribed_ = true;
}

void Subscriber::onMessage(mosquitto*, void* self, const ::mosquitto_message* m) {
  auto* s = static_cast<Subscriber*>(self);
  Received r{m->topic, std::string(static_cast<const char*>(m->payload), static_cast<std::size_t>(m->payloadlen)),
             nowNs()};
  std::lock_guard<std::mutex> lock(s->mutex_);
  s->got_.push_back(std::move(r));
}

bool Subscriber::waitSubscribed(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (subscribed_) return true;
    }
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

bool Subscriber::waitFor(std::size_t n, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (count() < n) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

std::vector<Received> Subscriber::messages() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return got_;
}

std::size_t Subscriber::count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return got_.size();
}

}  // namespace dtt::publish::testing
