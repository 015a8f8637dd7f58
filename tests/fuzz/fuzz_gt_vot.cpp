// dtt-eval's VOT reader (groundtruth.txt: x,y,w,h or polygon lines) through loadGroundTruth on the
// file, and the same file as dttlearn's regions file (dtt/regions.hpp), each region drawn as the
// mask dttlearn learns from. EvalError and RegionError are the only refusals.
#include "dtt/eval.hpp"
#include "dtt/regions.hpp"
#include "fuzz_util.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = (dtt_fuzz::scratchDir("gt-vot") / "groundtruth.txt").string();
  dtt_fuzz::writeFile(path, data, size);
  try {
    (void)dtt::eval::loadGroundTruth(path);
  } catch (const dtt::eval::EvalError& e) {
    dtt_fuzz::refused(e);
  }
  try {
    for (const dtt::Region& r : dtt::loadRegions(path)) (void)r.mask(cv::Size(64, 48));
  } catch (const dtt::RegionError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
