// dtt-eval's reader of detection JSON lines (dtt-detect and dttjson output). EvalError is its
// only refusal; the input is the whole file.
#include "dtt/eval.hpp"
#include "fuzz_util.hpp"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    (void)dtt::eval::parseDetections(in, "fuzz.jsonl");
  } catch (const dtt::eval::EvalError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
