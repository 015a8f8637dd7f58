#include "lmo_data.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace dtt::bench {

std::string dataDir(const std::string& flag_value) {
  if (!flag_value.empty()) return flag_value;
  if (const char* env = std::getenv("DTT_DATA")) return env;
  return DTT_DATA_DEFAULT;
}

const char* lmoName(int obj_id) {
  switch (obj_id) {
    case 1: return "ape";
    case 5: return "can";
    case 6: return "cat";
    case 8: return "driller";
    case 9: return "duck";
    case 10: return "eggbox";
    case 11: return "glue";
    case 12: return "holepuncher";
    default: return "unknown";
  }
}

std::vector<Frame> loadLmoScene(const std::string& data_dir) {
  const fs::path scene = fs::path(data_dir) / "lmo" / "test" / "000002";
  const fs::path rgb = scene / "rgb";
  if (!fs::is_directory(rgb)) throw std::runtime_error("LM-O frames not found: looked in " + rgb.string());
  std::ifstream gt_in(scene / "scene_gt.json"), info_in(scene / "scene_gt_info.json");
  if (!gt_in || !info_in) throw std::runtime_error("LM-O ground truth not found in " + scene.string());
  const nlohmann::json gt = nlohmann::json::parse(gt_in), info = nlohmann::json::parse(info_in);
  std::vector<Frame> frames;
  for (const auto& e : fs::directory_iterator(rgb)) {
    if (e.path().extension() != ".png") continue;
    Frame f;
    f.path = e.path().string();
    f.image_id = std::stoi(e.path().stem().string());
    const std::string key = std::to_string(f.image_id);
    if (!gt.contains(key) || !info.contains(key)) continue;
    for (size_t i = 0; i < gt[key].size() && i < info[key].size(); ++i) {
      const auto& b = info[key][i]["bbox_visib"];
      GtInstance g;
      g.obj_id = gt[key][i]["obj_id"].get<int>();
      g.box = cv::Rect(b[0].get<int>(), b[1].get<int>(), b[2].get<int>(), b[3].get<int>());
      g.visib_fract = info[key][i]["visib_fract"].get<double>();
      f.gt.push_back(g);
    }
    frames.push_back(std::move(f));
  }
  std::sort(frames.begin(), frames.end(), [](const Frame& a, const Frame& b) { return a.image_id < b.image_id; });
  if (frames.empty()) throw std::runtime_error("no LM-O frames with ground truth in " + rgb.string());
  return frames;
}

}  // namespace dtt::bench
