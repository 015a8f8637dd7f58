// A fleet on one machine: P publishers (one dtt::publish::Publisher each: its own connection
// and thread, as each camera's dttpublish has) send detection records at R messages per second
// each to a local mosquitto broker on loopback, for a bounded time; one subscriber receives
// them all. Reports the end-to-end latency percentiles (publish() to the subscriber's callback)
// and the loss, per rate.
//
//   dtt-bench-fleet [--publishers 100] [--rates 10,30] [--seconds 10] [--qos 1] [--objects 3]
//                   [--json out.json]
#include "dtt/publish/publisher.hpp"
#include "mqtt_testing.hpp"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
namespace pub = dtt::publish;

std::int64_t wallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double cpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::istringstream in(s.substr(s.rfind(')') + 2));
  std::string field;
  double ticks = 0;
  for (int i = 0; i < 13 && in >> field; ++i)
    if (i == 11 || i == 12) ticks += std::stod(field);  // utime, stime
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// A record the size and shape of dttpublish's: `objects` detections with boxes and poses.
nlohmann::json record(int stream, std::uint64_t seq, int objects) {
  nlohmann::json j;
  j["frame"] = seq;
  j["pts"] = seq * 33333333ull;
  j["width"] = 640;
  j["height"] = 480;
  j["objects"] = nlohmann::json::array();
  for (int i = 0; i < objects; ++i)
    j["objects"].push_back({{"object", "part-" + std::to_string(i)},
                            {"score", 91.25},
                            {"box", {120.5 + 40 * i, 88.0, 96.0, 84.0}},
                            {"template_id", 1234 + i},
                            {"rotation", 35.0},
                            {"scale", 1.1},
                            {"view_id", 17},
                            {"pose", {{"R", {0.98, -0.17, 0.0, 0.17, 0.98, 0.0, 0.0, 0.0, 1.0}},
                                      {"t", {12.5, -40.25, 612.0}}}}});
  j["stream"] = "cam" + std::to_string(stream);
  j["seq"] = seq;
  j["running_time"] = seq * 33333333ull;
  return j;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

struct Args {
  int publishers = 100;
  std::vector<double> rates = {10, 30};
  double seconds = 10;
  int qos = 1;
  int objects = 3;
  std::string json;
};

[[noreturn]] void usage(int rc) {
  std::fprintf(rc ? stderr : stdout,
               "Usage: dtt-bench-fleet [--publishers N] [--rates R1,R2,...] [--seconds S] [--qos 0|1|2]\n"
               "                       [--objects K] [--json FILE]\n"
               "Simulates N cameras publishing detection records (K objects each) at R messages/s each to a\n"
               "local mosquitto broker on loopback, S seconds per rate, and reports the latency percentiles\n"
               "and the loss. Defaults: 100 publishers, rates 10,30, 10 s, QoS 1, 3 objects.\n");
  std::exit(rc);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--help" || k == "-h") usage(0);
    if (i + 1 >= argc) usage(2);
    const std::string v = argv[++i];
    try {
      if (k == "--publishers") a.publishers = std::stoi(v);
      else if (k == "--seconds") a.seconds = std::stod(v);
      else if (k == "--qos") a.qos = std::stoi(v);
      else if (k == "--objects") a.objects = std::stoi(v);
      else if (k == "--json") a.json = v;
      else if (k == "--rates") {
        a.rates.clear();
        std::istringstream in(v);
        for (std::string r; std::getline(in, r, ',');) a.rates.push_back(std::stod(r));
      } else usage(2);
    } catch (const std::exception&) {
      std::fprintf(stderr, "dtt-bench-fleet: bad value \"%s\" for %s\n", v.c_str(), k.c_str());
      std::exit(2);
    }
  }
  if (a.publishers < 1 || a.publishers > 2000 || a.seconds <= 0 || a.seconds > 600 || a.rates.empty() ||
      a.qos < 0 || a.qos > 2 || a.objects < 0 || a.objects > 100) {
    std::fprintf(stderr, "dtt-bench-fleet: publishers 1-2000, seconds 0-600, qos 0-2, objects 0-100\n");
    std::exit(2);
  }
  for (double r : a.rates)
    if (r <= 0 || r > 1000) {
      std::fprintf(stderr, "dtt-bench-fleet: rates are 0-1000 messages/s per publisher\n");
      std::exit(2);
    }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  char tmpl[] = "/tmp/dtt-fleet-XXXXXX";
  if (!mkdtemp(tmpl)) {
    std::perror("dtt-bench-fleet: mkdtemp");
    return 1;
  }
  nlohmann::json out = {{"publishers", args.publishers}, {"seconds", args.seconds}, {"qos", args.qos},
                        {"objects", args.objects}, {"cores", std::thread::hardware_concurrency()},
                        {"rates", nlohmann::json::array()}};
  try {
    pub::testing::Broker broker(tmpl);
    broker.start();
    int phase = 0;
    for (double rate : args.rates) {
      const std::string topic_root = "fleet" + std::to_string(phase++);
      pub::testing::Subscriber sub(broker.address(), topic_root + "/+/detections", topic_root + "-sub");
      if (!sub.waitSubscribed(std::chrono::seconds(5))) throw std::runtime_error("the subscriber did not subscribe");
      pub::Settings s;
      s.host = "127.0.0.1";
      s.port = broker.port();
      s.qos = args.qos;
      std::vector<std::unique_ptr<pub::Publisher>> fleet;
      for (int i = 0; i < args.publishers; ++i) fleet.push_back(pub::makePublisher("mqtt", s));
      for (auto& p : fleet)  // all connected before the clock starts
        for (int t = 0; t < 500 && !p->counters().connected; ++t) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      const auto total = static_cast<std::uint64_t>(rate * args.seconds) * static_cast<std::uint64_t>(args.publishers);
      const auto period = std::chrono::duration<double>(1.0 / (rate * args.publishers));
      std::size_t payload_bytes = 0;
      const double cpu0 = cpuSeconds(broker.pid());
      const auto t0 = Clock::now();
      std::vector<std::uint64_t> seq(static_cast<std::size_t>(args.publishers), 0);
      for (std::uint64_t k = 0; k < total; ++k) {
        // Round robin over the fleet, evenly spaced: each camera at `rate`, phases staggered.
        std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(k)));
        const int cam = static_cast<int>(k % static_cast<std::uint64_t>(args.publishers));
        nlohmann::json j = record(cam, seq[cam]++, args.objects);
        j["wall_clock"] = wallNs();
        std::string payload = j.dump();
        payload_bytes += payload.size();
        fleet[cam]->publish({topic_root + "/cam" + std::to_string(cam) + "/detections", std::move(payload)});
      }
      const double send_s = std::chrono::duration<double>(Clock::now() - t0).count();
      for (auto& p : fleet) p->flush(std::chrono::seconds(10));
      sub.waitFor(total, std::chrono::seconds(10));
      const double broker_cpu = (cpuSeconds(broker.pid()) - cpu0) / send_s;
      std::uint64_t sent = 0, dropped = 0;
      for (auto& p : fleet) {
        p->close();
        sent += p->counters().sent;
        dropped += p->counters().dropped;
      }
      std::vector<double> lat_ms;
      std::set<std::pair<std::string, std::uint64_t>> unique;
      for (const auto& m : sub.messages()) {
        const auto j = nlohmann::json::parse(m.payload);
        if (unique.insert({j["stream"].get<std::string>(), j["seq"].get<std::uint64_t>()}).second)
          lat_ms.push_back(static_cast<double>(m.at_ns - j["wall_clock"].get<std::int64_t>()) / 1e6);
      }
      const std::uint64_t lost = total - unique.size();
      nlohmann::json r = {{"rate_per_publisher", rate}, {"messages", total}, {"msgs_per_s", total / send_s},
                          {"payload_bytes_mean", static_cast<double>(payload_bytes) / static_cast<double>(total)},
                          {"received_unique", unique.size()}, {"lost", lost},
                          {"loss", static_cast<double>(lost) / static_cast<double>(total)}, {"sent", sent},
                          {"dropped", dropped}, {"broker_cpu", broker_cpu},
                          {"latency_ms", {{"p50", percentile(lat_ms, 50)}, {"p90", percentile(lat_ms, 90)},
                                          {"p99", percentile(lat_ms, 99)}, {"p999", percentile(lat_ms, 99.9)},
                                          {"max", lat_ms.empty() ? 0 : *std::max_element(lat_ms.begin(), lat_ms.end())}}}};
      std::printf("fleet: %d publishers x %.0f msg/s = %.0f msg/s (%.0f B each) for %.1f s: latency p50 %.2f ms, "
                  "p90 %.2f, p99 %.2f, p99.9 %.2f, max %.2f; lost %llu of %llu (sent %llu, dropped %llu); "
                  "broker %.2f cores\n",
                  args.publishers, rate, total / send_s, r["payload_bytes_mean"].get<double>(), send_s,
                  percentile(lat_ms, 50), percentile(lat_ms, 90), percentile(lat_ms, 99), percentile(lat_ms, 99.9),
                  r["latency_ms"]["max"].get<double>(), static_cast<unsigned long long>(lost),
                  static_cast<unsigned long long>(total), static_cast<unsigned long long>(sent),
                  static_cast<unsigned long long>(dropped), broker_cpu);
      std::fflush(stdout);
      out["rates"].push_back(r);
    }
    broker.stop();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dtt-bench-fleet: %s\n", e.what());
    return 1;
  }
  std::system(("rm -rf " + std::string(tmpl)).c_str());
  if (!args.json.empty()) {
    std::ofstream f(args.json);
    f << out.dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "dtt-bench-fleet: cannot write %s\n", args.json.c_str());
      return 1;
    }
  }
  return 0;
}
