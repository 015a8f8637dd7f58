// Reader of detection JSON lines, from dtt-detect ("image" + "detections") or the dttjson element
// ("frame" + "objects").
#include "dtt/eval.hpp"

#include <cmath>
#include <fstream>
#include <istream>

namespace dtt::eval {

DetectionsFile parseDetections(std::istream& in, const std::string& name) {
  DetectionsFile out;
  out.path = name;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = name + ":" + std::to_string(n);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      throw EvalError(where + ": invalid JSON (" + e.what() + ")");
    }
    if (!j.is_object()) throw EvalError(where + ": each line must be a JSON object");
    FrameDetections f;
    f.line = n;
    if (j.contains("image")) {
      if (!j["image"].is_string() || j["image"].get<std::string>().empty())
        throw EvalError(where + ": \"image\" must be a non-empty string");
      f.image = j["image"].get<std::string>();
    }
    if (j.contains("frame")) {
      if (!j["frame"].is_number_integer() || j["frame"].get<long long>() < 0)
        throw EvalError(where + ": \"frame\" must be a non-negative integer");
      f.frame = j["frame"].get<long long>();
    }
    const char* list_name = j.contains("detections") ? "detections" : j.contains("objects") ? "objects" : nullptr;
    if (!list_name) throw EvalError(where + ": missing field \"detections\" (dtt-detect) or \"objects\" (dttjson)");
    const auto& list = j[list_name];
    if (!list.is_array()) throw EvalError(where + ": \"" + list_name + "\" must be an array");
    for (size_t k = 0; k < list.size(); ++k) {
      try {
        f.detections.push_back(recordFromJson(list[k]));
      } catch (const std::exception& e) {  // recordFromJson names the field
        throw EvalError(where + ": " + list_name + "[" + std::to_string(k) + "]: " + e.what());
      }
      const cv::Rect2d& b = f.detections.back().box;
      if (!(b.width >= 0 && b.height >= 0) || !std::isfinite(b.x + b.y + b.width + b.height))
        throw EvalError(where + ": " + list_name + "[" + std::to_string(k) + "]: \"box\" needs finite x, y and w, h >= 0");
    }
    out.frames.push_back(std::move(f));
  }
  if (in.bad()) throw EvalError(name + ": read error");
  return out;
}

DetectionsFile loadDetections(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw EvalError(path + ": cannot open file");
  return parseDetections(f, path);
}

}  // namespace dtt::eval
