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

// DTT_SIMD=scalar|sse|avx2 caps the level, e.g. to benchmark one path.
Level initial() {
  Level l = detected();
  if (const char* env = std::getenv("DTT_SIMD")) {
    if (!std::strcmp(env, "scalar")) l = Level::Scalar;
    else if (!std::strcmp(env, "sse")) l = std::min(l, Level::SSE);
  }
  return l;
}

std::atomic<int>& activeLevel() {
  static std::atomic<int> level{static_cast<int>(initial())};
  return level;
}

}  // namespace

Level detected() {
  static const Level level = probe();
  return level;
}

Level active() { return static_cast<Level>(activeLevel().load(std::memory_order_relaxed)); }

void setActive(Level level) {
  activeLevel().store(static_cast<int>(std::min(level, detected())), std::memory_order_relaxed);
}

const Kernels& kernels(Level level) {
  static const Kernels scalar{detail::sumRowsPaddedScalar,
                              detail::sumSpreadWindow16Scalar, detail::sumSpreadWindow8Scalar, detail::sumSpreadRuns8Scalar,
                              detail::responsesScalar};
  static const Kernels sse{detail::sumRowsPaddedSSE, detail::sumSpreadWindow16SSE,
                           detail::sumSpreadWindow8SSE, detail::sumSpreadRuns8SSE,
                           detail::responsesSSE};
  static const Kernels avx2{detail::sumRowsPaddedAVX2, detail::sumSpreadWindow16AVX2,
                            detail::sumSpreadWindow8AVX2, detail::sumSpreadRuns8AVX2,
                            detail::responsesAVX2};
  switch (std::min(level, detected())) {
    case Level::AVX2: return avx2;
    case Level::SSE: return sse;
    default: return scalar;
  }
}

const char* name(Level level) {
  switch (level) {
    case Level::AVX2: return "avx2";
    case Level::SSE: return "sse";
    default: return "scalar";
  }
}

}  // namespace dtt::simd
