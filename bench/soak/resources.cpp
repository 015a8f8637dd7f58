#include "resources.hpp"

#include <dirent.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace soak {

bool readProcess(Sample& s, std::string& error) {
  std::ifstream status("/proc/self/status");
  if (!status) {
    error = "cannot read /proc/self/status";
    return false;
  }
  bool have_rss = false, have_threads = false;
  std::string line;
  while (std::getline(status, line)) {
    long v = 0;
    if (std::sscanf(line.c_str(), "VmRSS: %ld kB", &v) == 1) {
      s.rss_mib = v / 1024.0;
      have_rss = true;
    } else if (std::sscanf(line.c_str(), "Threads: %ld", &v) == 1) {
      s.threads = static_cast<int>(v);
      have_threads = true;
    }
  }
  if (!have_rss || !have_threads) {
    error = "no VmRSS or Threads line in /proc/self/status";
    return false;
  }
  DIR* dir = opendir("/proc/self/fd");
  if (!dir) {
    error = std::string("cannot list /proc/self/fd: ") + std::strerror(errno);
    return false;
  }
  int n = 0;
  while (const dirent* e = readdir(dir))
    if (e->d_name[0] != '.') ++n;
  closedir(dir);
  s.fds = n - 1;  // the listing's own descriptor
  return true;
}

namespace {

std::string fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

}  // namespace

Verdict checkGrowth(const std::vector<Sample>& samples, const Rule& rule) {
  Verdict v;
  std::vector<const Sample*> warm, after;
  for (const Sample& s : samples) (s.t <= rule.warmup_s ? warm : after).push_back(&s);
  if (warm.empty() || after.size() < 3) {
    v.failures.push_back(fmt("too few samples to judge growth: %.0f in the warm-up (up to t=%.1f s), %.0f after it "
                             "(need 1 and 3)",
                             static_cast<double>(warm.size()), rule.warmup_s, static_cast<double>(after.size())));
    return v;
  }
  int fd_base = 0, thr_base = 0;
  double rss_base = 0;
  for (const Sample* s : warm) {
    fd_base = std::max(fd_base, s->fds);
    thr_base = std::max(thr_base, s->threads);
    rss_base = std::max(rss_base, s->rss_mib);
  }
  // fds and threads: the first sample above the baseline, and the highest one.
  auto countRule = [&](const char* what, int base, int Sample::*field) {
    const Sample* first = nullptr;
    int top = base;
    for (const Sample* s : after) {
      if (s->*field > base && !first) first = s;
      top = std::max(top, s->*field);
    }
    if (first)
      v.failures.push_back(fmt(what, base, top, first->t, first->*field));
    return top;
  };
  const int fd_top = countRule("open fds grew from %.0f (warm-up maximum) to %.0f (first above it at t=%.1f s: %.0f)",
                               fd_base, &Sample::fds);
  const int thr_top = countRule("threads grew from %.0f (warm-up maximum) to %.0f (first above it at t=%.1f s: %.0f)",
                                thr_base, &Sample::threads);
  // RSS: the median of the last third of all samples.
  const size_t n = samples.size(), from = n - std::max<size_t>(1, n / 3);
  std::vector<double> tail;
  for (size_t i = from; i < n; ++i) tail.push_back(samples[i].rss_mib);
  std::sort(tail.begin(), tail.end());
  const double median = tail.size() % 2 ? tail[tail.size() / 2] : 0.5 * (tail[tail.size() / 2 - 1] + tail[tail.size() / 2]);
  const double margin = std::max(rule.rss_margin_mib, rule.rss_margin_frac * rss_base);
  if (median > rss_base + margin)
    v.failures.push_back(fmt("RSS grew from %.1f MiB (warm-up maximum) to %.1f MiB (median of the last third, t=%.0f s "
                             "on), more than the margin of %.1f MiB",
                             rss_base, median, samples[from].t, margin));
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "warm-up up to t=%.1f s (%zu samples): max rss %.1f MiB, fds %d, threads %d; after it (%zu samples): "
                "max fds %d, threads %d, rss median of the last third %.1f MiB (limit %.1f MiB), rss trend %+.2f "
                "MiB/min",
                rule.warmup_s, warm.size(), rss_base, fd_base, thr_base, after.size(), fd_top, thr_top, median,
                rss_base + margin, rssSlopeMiBPerMinute(samples, rule.warmup_s));
  v.summary = buf;
  return v;
}

double rssSlopeMiBPerMinute(const std::vector<Sample>& samples, double warmup_s) {
  double n = 0, st = 0, sr = 0, stt = 0, str = 0;
  for (const Sample& s : samples) {
    if (s.t <= warmup_s) continue;
    n += 1;
    st += s.t;
    sr += s.rss_mib;
    stt += s.t * s.t;
    str += s.t * s.rss_mib;
  }
  const double den = n * stt - st * st;
  return n < 2 || den <= 0 ? 0 : 60 * (n * str - st * sr) / den;
}

}  // namespace soak
