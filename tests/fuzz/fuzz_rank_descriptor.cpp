// The ranking network's descriptor (dtt-ranker JSON: input, prototypes), read by dttrank,
// dtt-rank and dtt-detect --rank. RankerError is its only refusal; the ONNX file itself is
// OpenCV's reader and not fuzzed here.
#include "dtt/rank.hpp"
#include "fuzz_util.hpp"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)dtt::RankerDescription::parse(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const dtt::RankerError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
