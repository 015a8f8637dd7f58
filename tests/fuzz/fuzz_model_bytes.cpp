// The model reader on raw file bytes: header, size and checksum checks first (most mutations stop
// at the CRC; fuzz-model-payload gets past it). ModelError is the reader's only refusal.
#include "fuzz_util.hpp"
#include "model_check.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const dtt::Model m = dtt::parseModel(reinterpret_cast<const char*>(data), size, "fuzz");
    dtt_fuzz::checkRoundTrip(m);
  } catch (const dtt::ModelError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
