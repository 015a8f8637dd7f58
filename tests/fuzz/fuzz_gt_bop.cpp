// dtt-eval's BOP scene reader through loadGroundTruth on a scene folder. The input holds the
// scene's files separated by NUL bytes (which valid JSON never contains), in this order:
// scene_gt.json, scene_gt_info.json, scene_camera.json, ../../models/models_info.json and an
// obj_id -> name file (GtOptions::names_file). Files the input lacks are absent, so the
// reader's handling of missing optional files is fuzzed too. EvalError is its only refusal.
#include "dtt/eval.hpp"
#include "fuzz_util.hpp"

#include <cstdint>
#include <cstring>
#include <filesystem>

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The real layout: <dataset>/test/<scene>/ with the models two levels up.
  static const fs::path root = dtt_fuzz::scratchDir("gt-bop");
  static const fs::path scene = root / "test" / "000002";
  const fs::path files[] = {scene / "scene_gt.json", scene / "scene_gt_info.json", scene / "scene_camera.json",
                            root / "models" / "models_info.json", root / "names.json"};
  static const bool once = [] {  // frame files the reader lists for frame-numbered detections
    dtt_fuzz::writeFile(scene / "rgb" / "000000.png", "");
    dtt_fuzz::writeFile(scene / "rgb" / "000003.png", "");
    return true;
  }();
  (void)once;
  const uint8_t* p = data;
  const uint8_t* end = data + size;
  size_t k = 0;
  for (; k < std::size(files) && (p < end || k == 0); ++k) {
    const uint8_t* nul = static_cast<const uint8_t*>(std::memchr(p, 0, static_cast<size_t>(end - p)));
    const uint8_t* stop = nul ? nul : end;
    dtt_fuzz::writeFile(files[k], p, static_cast<size_t>(stop - p));
    p = nul ? nul + 1 : end;
  }
  for (size_t i = k; i < std::size(files); ++i) {
    std::error_code ec;
    fs::remove(files[i], ec);
  }
  dtt::eval::GtOptions opts;
  if (k == std::size(files)) opts.names_file = files[4].string();
  try {
    (void)dtt::eval::loadGroundTruth(scene.string(), opts);
  } catch (const dtt::eval::EvalError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
