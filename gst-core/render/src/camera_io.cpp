#include "dtt/camera_io.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

namespace dtt {
namespace {

double number(const nlohmann::json& j, const char* key, const std::string& name) {
  if (!j.contains(key)) throw CameraError(name + ": missing \"" + key + "\"");
  if (!j[key].is_number()) throw CameraError(name + ": \"" + key + "\" must be a number");
  return j[key].get<double>();
}

int optionalSize(const nlohmann::json& j, const char* key, const std::string& name) {
  if (!j.contains(key)) return 0;
  if (!j[key].is_number_integer() || j[key].get<long long>() < 0 || j[key].get<long long>() > 1 << 16)
    throw CameraError(name + ": \"" + key + "\" must be a non-negative integer");
  return j[key].get<int>();
}

Camera fromObject(const nlohmann::json& j, const std::string& name) {
  Camera c;
  if (j.contains("cam_K")) {
    const auto& k = j["cam_K"];
    if (!k.is_array() || k.size() != 9) throw CameraError(name + ": \"cam_K\" must be an array of 9 numbers");
    for (const auto& v : k)
      if (!v.is_number()) throw CameraError(name + ": \"cam_K\" must be an array of 9 numbers");
    c.fx = k[0].get<double>();
    c.cx = k[2].get<double>();
    c.fy = k[4].get<double>();
    c.cy = k[5].get<double>();
  } else {
    c.fx = number(j, "fx", name);
    c.fy = number(j, "fy", name);
    c.cx = number(j, "cx", name);
    c.cy = number(j, "cy", name);
  }
  c.width = optionalSize(j, "width", name);
  c.height = optionalSize(j, "height", name);
  if (!(c.fx > 0) || !(c.fy > 0)) throw CameraError(name + ": the focal lengths fx, fy must be positive");
  c.valid = true;
  return c;
}

}  // namespace

Camera parseCamera(const std::string& text, const std::string& name) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for a number like 1e999
    throw CameraError(name + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw CameraError(name + ": expected a JSON object");
  if (j.contains("fx") || j.contains("cam_K")) return fromObject(j, name);
  // BOP scene_camera.json: {"<image id>": {"cam_K": [...], ...}, ...}.
  if (!j.empty() && j.begin()->is_object() && j.begin()->contains("cam_K"))
    return fromObject(*j.begin(), name + " (image " + j.begin().key() + ")");
  throw CameraError(name + ": no intrinsics found (expected \"fx\", \"fy\", \"cx\", \"cy\" or \"cam_K\")");
}

Camera loadCamera(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw CameraError(path + ": cannot open the camera file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseCamera(ss.str(), path);
}

}  // namespace dtt
