#include "dtt/simd.hpp"

#include "simd/kernels.hpp"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>

namespace dtt::simd {
namespace {

Level probe() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) return Level::AVX2;
  if (__builtin_cpu_supports("sse4.1") && __builtin_cpu_supports("ssse3")) return Level::SSE;
  return Level::Scalar;
}

// DTT_SIMD=scalar|sse caps the level for the whole process (setActive too), e.g. to run or
// benchmark one path; anything else leaves detected().
Level cap() {
  Level l = detected();
  if (const char* env = std::getenv("DTT_SIMD")) {
    if (!std::strcmp(env, "scalar")) l = Level::Scalar;
    else if (!std::strcmp(env, "sse")) l = std::min(l, Level::SSE);
  }
  return l;
}

std::atomic<int>& activeLevel() {
  static std::atomic<int> level{static_cast<int>(allowed())};
  return level;
}

}  // namespace

Level detected() {
  static const Level level = probe();
  return level;
}

Level allowed() {
  static const Level level = cap();
  return level;
}

Level active() { return static_cast<Level>(activeLevel().load(std::memory_order_relaxed)); }

void setActive(Level level) {
  activeLevel().store(static_cast<int>(std::min(level, allowed())), std::memory_order_relaxed);
}

// One table per level, filled by name from the per-ISA files (detail::<entry><ISA>).
#define DTT_KERNEL_TABLE(ISA)                                  \
  [] {                                                         \
    Kernels k{};                                               \
    k.sumRowsPadded = detail::sumRowsPadded##ISA;              \
    k.sumRowsGated = detail::sumRowsGated##ISA;                \
    k.sumSpreadWindow16 = detail::sumSpreadWindow16##ISA;      \
    k.sumSpreadWindow8 = detail::sumSpreadWindow8##ISA;        \
    k.sumSpreadRuns8 = detail::sumSpreadRuns8##ISA;            \
    k.responses = detail::responses##ISA;                      \
    k.cellsAtGate = detail::cellsAtGate##ISA;                  \
    k.markedRuns = detail::markedRuns##ISA;                    \
    k.keepPeaks = detail::keepPeaks##ISA;                      \
    k.gradientRow3 = detail::gradientRow3##ISA;                \
    k.gradientRow1 = detail::gradientRow1##ISA;                \
    k.sobelFlagsRow3 = detail::sobelFlagsRow3##ISA;            \
    k.sobelFlagsRow1 = detail::sobelFlagsRow1##ISA;            \
    k.histogramRow = detail::histogramRow##ISA;                \
    k.voteRow = detail::voteRow##ISA;                          \
    return k;                                                  \
  }()

const Kernels& kernels(Level level) {
  static const Kernels scalar = DTT_KERNEL_TABLE(Scalar);
  static const Kernels sse = DTT_KERNEL_TABLE(SSE);
  static const Kernels avx2 = DTT_KERNEL_TABLE(AVX2);
  switch (std::min(level, detected())) {
    case Level::AVX2: return avx2;
    case Level::SSE: return sse;
    default: return scalar;
  }
}

#undef DTT_KERNEL_TABLE

const char* name(Level level) {
  switch (level) {
    case Level::AVX2: return "avx2";
    case Level::SSE: return "sse";
    default: return "scalar";
  }
}

}  // namespace dtt::simd
