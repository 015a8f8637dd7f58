// Ground-truth readers: BOP scenes, VOT groundtruth.txt and the plain JSON box list.
#include "dtt/eval.hpp"
#include "json_util.hpp"
#include "dtt/regions.hpp"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace fs = std::filesystem;

namespace dtt::eval {
namespace {

using detail::field;
using detail::numbers;

std::string objIdName(int id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "obj_%06d", id);
  return buf;
}

int parseObjIdKey(const std::string& key, const std::string& where) {
  char* end = nullptr;
  const long v = std::strtol(key.c_str(), &end, 10);
  if (key.empty() || *end != '\0' || v < 0 || v > 1000000000)
    throw EvalError(where + ": key \"" + key + "\" is not a non-negative integer id");
  return static_cast<int>(v);
}

std::map<int, std::string> loadNames(const std::string& path) {
  const nlohmann::json j = detail::parseJsonFile(path);
  if (!j.is_object()) throw EvalError(path + ": a names file is a JSON object {\"1\": \"ape\", ...}");
  std::map<int, std::string> names;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const int id = parseObjIdKey(it.key(), path);
    if (!it.value().is_string() || it.value().get<std::string>().empty())
      throw EvalError(path + ": the name of object " + it.key() + " must be a non-empty string");
    names[id] = it.value().get<std::string>();
  }
  return names;
}

// More transforms than any real object has (BOP's: a continuous axis times a few discrete ones)
// would only make the pose metrics crawl; such a file is refused.
constexpr size_t kMaxSymmetries = 100000;

// The 4x4 model-to-model symmetry transforms; continuous ones sampled every degree.
Symmetries loadSymmetries(const nlohmann::json& info, const std::string& where) {
  Symmetries discrete;
  discrete.R.push_back(cv::Matx33d::eye());
  discrete.t.push_back(cv::Vec3d(0, 0, 0));
  if (info.contains("symmetries_discrete")) {
    const auto& list = info["symmetries_discrete"];
    if (!list.is_array()) throw EvalError(where + ": \"symmetries_discrete\" must be an array");
    if (list.size() >= kMaxSymmetries)
      throw EvalError(where + ": " + std::to_string(list.size()) + " discrete symmetries, more than " +
                      std::to_string(kMaxSymmetries) + " transforms");
    for (size_t k = 0; k < list.size(); ++k) {
      const std::string w = where + ", symmetries_discrete[" + std::to_string(k) + "]";
      if (!list[k].is_array() || list[k].size() != 16) throw EvalError(w + ": must be 16 numbers (4x4 row-major)");
      cv::Matx33d R;
      cv::Vec3d t;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R(r, c) = detail::number(list[k][r * 4 + c], "symmetries_discrete", w);
        t[r] = detail::number(list[k][r * 4 + 3], "symmetries_discrete", w);
      }
      discrete.R.push_back(R);
      discrete.t.push_back(t);
    }
  }
  if (!info.contains("symmetries_continuous")) return discrete;
  const auto& list = info["symmetries_continuous"];
  if (!list.is_array()) throw EvalError(where + ": \"symmetries_continuous\" must be an array");
  const size_t total = discrete.R.size() * (1 + 359 * list.size());
  if (total > kMaxSymmetries)
    throw EvalError(where + ": " + std::to_string(discrete.R.size() - 1) + " discrete and " +
                    std::to_string(list.size()) + " continuous symmetries make more than " +
                    std::to_string(kMaxSymmetries) + " transforms");
  Symmetries out = discrete;
  for (size_t k = 0; k < list.size(); ++k) {
    const std::string w = where + ", symmetries_continuous[" + std::to_string(k) + "]";
    const auto axis = numbers(list[k], "axis", 3, w);
    const auto offset = numbers(list[k], "offset", 3, w);
    cv::Vec3d a(axis[0], axis[1], axis[2]);
    const double n = cv::norm(a);
    if (n <= 0) throw EvalError(w + ": \"axis\" must not be zero");
    a /= n;
    const cv::Vec3d o(offset[0], offset[1], offset[2]);
    for (int deg = 1; deg < 360; ++deg) {
      cv::Matx33d Rc;
      cv::Rodrigues(a * (deg * CV_PI / 180.0), Rc);
      const cv::Vec3d tc = o - Rc * o;  // rotate about the axis through `offset`
      for (size_t d = 0; d < discrete.R.size(); ++d) {
        out.R.push_back(Rc * discrete.R[d]);
        out.t.push_back(Rc * discrete.t[d] + tc);
      }
    }
  }
  return out;
}

void addBopSymmetries(GroundTruth& gt, const std::string& path) {
  const nlohmann::json j = detail::parseJsonFile(path);
  if (!j.is_object()) throw EvalError(path + ": models_info must be a JSON object keyed by obj_id");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const int id = parseObjIdKey(it.key(), path);
    Symmetries s = loadSymmetries(it.value(), path + ": object " + it.key());
    if (s.R.size() > 1) gt.symmetries[id] = std::move(s);
  }
}

// Diameters, and (with a reader) the vertices of obj_XXXXXX.ply beside models_info.json,
// thinned evenly to 2,000 points.
void addBopModels(GroundTruth& gt, const std::string& path,
                  const std::function<std::vector<cv::Vec3f>(const std::string&)>& read) {
  const nlohmann::json j = detail::parseJsonFile(path);
  for (auto it = j.begin(); it != j.end(); ++it) {
    const int id = parseObjIdKey(it.key(), path);
    if (it.value().contains("diameter"))
      gt.diameters[id] = detail::number(it.value()["diameter"], "diameter", path + ": object " + it.key());
    if (!read) continue;
    char name[32];
    std::snprintf(name, sizeof name, "obj_%06d.ply", id);
    const fs::path ply = fs::path(path).parent_path() / name;
    std::error_code ec;
    if (!fs::exists(ply, ec)) continue;
    std::vector<cv::Vec3f> v = read(ply.string());
    if (v.size() > 2000) {
      std::vector<cv::Vec3f> thin;
      const double step = static_cast<double>(v.size()) / 2000;
      for (int i = 0; i < 2000; ++i) thin.push_back(v[static_cast<size_t>(i * step)]);
      v.swap(thin);
    }
    if (!v.empty()) gt.points[id] = std::move(v);
  }
}

std::string baseName(const std::string& p) { return fs::path(p).filename().string(); }

}  // namespace

const std::map<int, std::string>& lmoNames() {
  static const std::map<int, std::string> names = {{1, "ape"},   {5, "can"},     {6, "cat"},   {8, "driller"},
                                                   {9, "duck"},  {10, "eggbox"}, {11, "glue"}, {12, "holepuncher"}};
  return names;
}

GtFormat detectGtFormat(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    if (fs::exists(fs::path(path) / "scene_gt.json")) return GtFormat::Bop;
    if (fs::exists(fs::path(path) / "groundtruth.txt")) return GtFormat::Vot;
    throw EvalError(path + ": no scene_gt.json (BOP) or groundtruth.txt (VOT) in this folder");
  }
  if (!fs::exists(path, ec)) throw EvalError(path + ": no such file or folder");
  const std::string name = baseName(path), ext = fs::path(path).extension().string();
  if (name == "scene_gt.json" || name == "scene_gt_info.json") return GtFormat::Bop;
  if (ext == ".txt") return GtFormat::Vot;
  if (ext == ".json") return GtFormat::JsonBoxes;
  throw EvalError(path + ": unknown ground-truth format (expected a BOP scene folder, a VOT groundtruth.txt "
                  "or a .json box list)");
}

GroundTruth loadGroundTruth(const std::string& path, const GtOptions& opts) {
  switch (detectGtFormat(path)) {
    case GtFormat::Bop: {
      const bool dir = fs::is_directory(path);
      return loadBop(dir ? path : fs::path(path).parent_path().string(), opts);
    }
    case GtFormat::Vot:
      return loadVot(fs::is_directory(path) ? (fs::path(path) / "groundtruth.txt").string() : path);
    case GtFormat::JsonBoxes:
      return loadJsonBoxes(path);
  }
  throw EvalError(path + ": unknown ground-truth format");
}

GroundTruth loadBop(const std::string& scene_dir, const GtOptions& opts) {
  const fs::path dir = scene_dir.empty() ? fs::path(".") : fs::path(scene_dir);
  const std::string gt_path = (dir / "scene_gt.json").string(), info_path = (dir / "scene_gt_info.json").string();
  const nlohmann::json gt_j = detail::parseJsonFile(gt_path);
  if (!fs::exists(info_path)) throw EvalError(info_path + ": missing (BOP boxes come from scene_gt_info.json)");
  const nlohmann::json info_j = detail::parseJsonFile(info_path);
  if (!gt_j.is_object()) throw EvalError(gt_path + ": must be a JSON object keyed by image id");
  if (!info_j.is_object()) throw EvalError(info_path + ": must be a JSON object keyed by image id");

  std::map<int, std::string> names = opts.names_file.empty() ? lmoNames() : loadNames(opts.names_file);
  GroundTruth gt;
  gt.format = GtFormat::Bop;
  gt.source = gt_path;
  const char* box_field = opts.bbox == BoxKind::Visible ? "bbox_visib" : "bbox_obj";
  for (auto it = gt_j.begin(); it != gt_j.end(); ++it) {
    const std::string key = std::to_string(parseObjIdKey(it.key(), gt_path));
    const std::string where_img = "image \"" + it.key() + "\"";
    if (!it.value().is_array()) throw EvalError(gt_path + ": " + where_img + " must hold an array of instances");
    auto info_it = info_j.find(it.key());
    if (info_it == info_j.end()) throw EvalError(info_path + ": " + where_img + " is in scene_gt.json but not here");
    if (!info_it->is_array() || info_it->size() != it.value().size())
      throw EvalError(info_path + ": " + where_img + " must list as many instances as scene_gt.json (" +
                      std::to_string(it.value().size()) + ")");
    auto& list = gt.images[key];
    for (size_t k = 0; k < it.value().size(); ++k) {
      const std::string w_gt = gt_path + ": " + where_img + ", instance " + std::to_string(k);
      const std::string w_info = info_path + ": " + where_img + ", instance " + std::to_string(k);
      const auto& g = it.value()[k];
      const auto& in = (*info_it)[k];
      GtInstance inst;
      const auto& id_j = field(g, "obj_id", w_gt);
      if (!id_j.is_number_integer() || id_j.get<long long>() < 0)
        throw EvalError(w_gt + ": \"obj_id\" must be a non-negative integer");
      inst.obj_id = id_j.get<int>();
      inst.pose = detail::poseFromRt(numbers(g, "cam_R_m2c", 9, w_gt), numbers(g, "cam_t_m2c", 3, w_gt));
      inst.box = detail::boxField(in, box_field, w_info);
      inst.visib_fract = in.contains("visib_fract") ? detail::number(in["visib_fract"], "visib_fract", w_info) : 1.0;
      list.push_back(inst);
      if (!gt.aliases.count(inst.obj_id)) {
        auto& a = gt.aliases[inst.obj_id];
        if (names.count(inst.obj_id)) a.push_back(names[inst.obj_id]);
        a.push_back(objIdName(inst.obj_id));
        a.push_back(std::to_string(inst.obj_id));
      }
    }
  }
  for (auto it = info_j.begin(); it != info_j.end(); ++it)
    if (!gt_j.contains(it.key()))
      throw EvalError(info_path + ": image \"" + it.key() + "\" is here but not in scene_gt.json");

  // Frame-numbered detections (from a GStreamer pipeline over rgb/) map to the sorted file names.
  std::error_code ec;
  if (fs::is_directory(dir / "rgb", ec)) {
    for (const auto& e : fs::directory_iterator(dir / "rgb", ec))
      if (e.is_regular_file()) gt.frame_files.push_back(e.path().filename().string());
    std::sort(gt.frame_files.begin(), gt.frame_files.end());
  }
  std::string info_file = opts.models_info;
  if (info_file.empty()) {
    const fs::path auto_info = dir / ".." / ".." / "models" / "models_info.json";
    if (fs::exists(auto_info, ec)) info_file = auto_info.lexically_normal().string();
  }
  if (!info_file.empty()) {
    addBopSymmetries(gt, info_file);
    addBopModels(gt, info_file, opts.read_points);
  }
  // Intrinsics per image, for the projected-distance metric (MSPD).
  const fs::path cam_path = dir / "scene_camera.json";
  if (fs::exists(cam_path, ec)) {
    const nlohmann::json cams = detail::parseJsonFile(cam_path.string());
    if (!cams.is_object()) throw EvalError(cam_path.string() + ": must be a JSON object keyed by image id");
    for (auto it = cams.begin(); it != cams.end(); ++it) {
      if (!it.value().is_object() || !it.value().contains("cam_K")) continue;
      const std::vector<double> k = numbers(it.value(), "cam_K", 9, cam_path.string() + ": image " + it.key());
      gt.cameras[it.key()] = cv::Matx33d(k.data());
    }
  }
  return gt;
}

GroundTruth loadVot(const std::string& path) {
  const std::string text = detail::readFile(path);
  GroundTruth gt;
  gt.format = GtFormat::Vot;
  gt.source = path;
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  while (!lines.empty() && lines.back().find_first_not_of(" \t") == std::string::npos) lines.pop_back();
  for (size_t i = 0; i < lines.size(); ++i) {
    auto& list = gt.images[std::to_string(i)];
    Region r;
    try {
      r = parseRegion(lines[i], path + ":" + std::to_string(i + 1));
    } catch (const RegionError& e) {
      throw EvalError(e.what());
    }
    if (!r.present()) continue;  // a frame without the target holds no instance
    GtInstance inst;
    inst.box = r.box();
    list.push_back(inst);
  }
  if (lines.empty()) throw EvalError(path + ": empty ground-truth file");
  return gt;
}

GroundTruth loadJsonBoxes(const std::string& path) {
  const nlohmann::json j = detail::parseJsonFile(path);
  GroundTruth gt;
  gt.format = GtFormat::JsonBoxes;
  gt.source = path;
  const auto& images = field(j, "images", path);
  if (!images.is_array()) throw EvalError(path + ": \"images\" must be an array");
  for (size_t i = 0; i < images.size(); ++i) {
    const std::string where = path + ": images[" + std::to_string(i) + "]";
    const auto& im = images[i];
    if (!im.is_object()) throw EvalError(where + ": expected a JSON object");
    std::string key;
    if (im.contains("image")) {
      if (!im["image"].is_string()) throw EvalError(where + ": \"image\" must be a string");
      key = baseName(im["image"].get<std::string>());
    } else if (im.contains("frame")) {
      if (!im["frame"].is_number_integer()) throw EvalError(where + ": \"frame\" must be an integer");
      key = "#" + std::to_string(im["frame"].get<long long>());
    } else {
      throw EvalError(where + ": needs \"image\" (file name) or \"frame\" (number)");
    }
    if (gt.images.count(key)) throw EvalError(where + ": image \"" + key + "\" is listed twice");
    auto& list = gt.images[key];
    const auto& objs = field(im, "objects", where);
    if (!objs.is_array()) throw EvalError(where + ": \"objects\" must be an array");
    for (size_t k = 0; k < objs.size(); ++k) {
      const std::string w = where + ".objects[" + std::to_string(k) + "]";
      const auto& o = objs[k];
      GtInstance inst;
      const auto& name = field(o, "object", w);
      if (!name.is_string() || name.get<std::string>().empty())
        throw EvalError(w + ": \"object\" must be a non-empty string");
      inst.object = name.get<std::string>();
      inst.box = detail::boxField(o, "box", w);
      if (o.contains("difficult")) {
        if (!o["difficult"].is_boolean()) throw EvalError(w + ": \"difficult\" must be true or false");
        inst.difficult = o["difficult"].get<bool>();
      }
      if (o.contains("visib_fract")) inst.visib_fract = detail::number(o["visib_fract"], "visib_fract", w);
      if (o.contains("pose")) {
        const auto& p = o["pose"];
        inst.pose = detail::poseFromRt(numbers(p, "R", 9, w + ".pose"), numbers(p, "t", 3, w + ".pose"));
      }
      list.push_back(inst);
    }
  }
  return gt;
}

}  // namespace dtt::eval
