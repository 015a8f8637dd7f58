// The process resources the soak test watches (read from /proc), and the rule that says when
// they grew. No GStreamer here, so the rule can be read (and reasoned about) on its own.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace soak {

struct Sample {
  double t = 0;         // seconds since the pipeline reached PLAYING
  double rss_mib = 0;   // VmRSS of /proc/self/status
  int fds = 0;          // entries of /proc/self/fd (the directory's own descriptor not counted)
  int threads = 0;      // Threads of /proc/self/status
  uint64_t frames = 0;  // frames that reached the main branch's sink so far
};

// Fills rss_mib, fds and threads; false (with `error`) when /proc cannot be read.
bool readProcess(Sample& s, std::string& error);

// The growth rule (README.md, "The rule"):
//   - the baseline is every sample with t <= warmup_s: its maxima of fds, threads and RSS;
//   - fds and threads: no later sample may exceed the baseline maximum. They are counts of
//     things that are created and destroyed exactly; once every setting and model has been
//     used during the warm-up, nothing legitimate creates more;
//   - RSS: the median of the last third of all samples may exceed the baseline maximum by at
//     most max(rss_margin_mib, rss_margin_frac * baseline). Even sampled right after
//     malloc_trim, RSS moves by several MiB without any leak (frames and pyramids in flight,
//     partly used pages); the median ignores a late peak; a leak keeps growing and is caught.
struct Rule {
  double warmup_s = 10;
  double rss_margin_mib = 16;
  double rss_margin_frac = 0.10;
};

struct Verdict {
  std::vector<std::string> failures;  // one sentence each: which resource, from what to what
  std::string summary;                // the numbers the rule compared, one line
};

// Needs at least one sample in the warm-up and three after it (else a failure says so).
Verdict checkGrowth(const std::vector<Sample>& samples, const Rule& rule);

// Least-squares slope of RSS over the samples after the warm-up, MiB per minute (information
// only: a leak shows as a steady positive slope, allocator noise as none).
double rssSlopeMiBPerMinute(const std::vector<Sample>& samples, double warmup_s);

}  // namespace soak
