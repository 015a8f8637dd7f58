// Camera intrinsics from JSON files: {"fx", "fy", "cx", "cy", "width", "height"} (BOP camera.json),
// {"cam_K": [9 numbers]}, or a BOP scene_camera.json (the first image's cam_K is taken).
#pragma once

#include "dtt/types.hpp"

#include <stdexcept>
#include <string>

namespace dtt {

// Thrown by loadCamera; what() names the file and the field at fault.
class CameraError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Width and height are optional in the file (0 when absent); fx, fy must be positive.
Camera loadCamera(const std::string& path);
// Same from JSON text; `name` is used in error messages.
Camera parseCamera(const std::string& text, const std::string& name);

}  // namespace dtt
