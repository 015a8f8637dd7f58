// What every model the reader accepts must satisfy: it saves (modelBytes), and what it saves reads
// back and saves to the same bytes again. A violation aborts, so libFuzzer keeps the input.
#pragma once

#include "dtt/model.hpp"

#include <cstdio>
#include <cstdlib>
#include <vector>

namespace dtt_fuzz {

inline void checkRoundTrip(const dtt::Model& model) {
  std::vector<char> bytes, again;
  try {
    bytes = dtt::modelBytes(model, "fuzz");
    again = dtt::modelBytes(dtt::parseModel(bytes.data(), bytes.size(), "fuzz-again"), "fuzz-again");
  } catch (const dtt::ModelError& e) {
    std::fprintf(stderr, "round trip of an accepted model failed: %s\n", e.what());
    std::abort();
  }
  if (again != bytes) {
    std::fprintf(stderr, "round trip changed the model bytes (%zu -> %zu)\n", bytes.size(), again.size());
    std::abort();
  }
}

}  // namespace dtt_fuzz
