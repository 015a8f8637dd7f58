// dtt-eval's plain JSON box list ({"images": [{"image"|"frame", "objects": [...]}]}) through
// loadGroundTruth on a .json file. EvalError is its only refusal.
#include "dtt/eval.hpp"
#include "fuzz_util.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = (dtt_fuzz::scratchDir("gt-json") / "boxes.json").string();
  dtt_fuzz::writeFile(path, data, size);
  try {
    (void)dtt::eval::loadGroundTruth(path);
  } catch (const dtt::eval::EvalError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
