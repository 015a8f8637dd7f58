// The camera intrinsics reader (camera.json, cam_K, scene_camera.json), used by dtt-train --camera
// and dtt-detect. CameraError is its only refusal.
#include "dtt/camera_io.hpp"
#include "fuzz_util.hpp"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)dtt::parseCamera(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const dtt::CameraError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
