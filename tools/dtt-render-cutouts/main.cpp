// dtt-render-cutouts: renders meshes at random poses and writes each view as a cut-out (colour
// with the mask as alpha), the raw material the ranking network's composites are pasted from.
#include "cli.hpp"

#include "dtt/atomic_file.hpp"
#include "dtt/camera_io.hpp"
#include "dtt/mesh.hpp"
#include "dtt/mesh_train.hpp"
#include "dtt/render.hpp"
#include "dtt/view_sampling.hpp"

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

namespace fs = std::filesystem;

namespace {

const char* kTool = "dtt-render-cutouts";

void help() {
  std::printf(
      "Usage: dtt-render-cutouts --mesh NAME=MESH [--mesh NAME=MESH ...] --camera CAMERA.json --out DIR [options]\n"
      "Renders each mesh at random poses and writes DIR/NAME/NNNN.png: the view cut to its\n"
      "silhouette's box (plus a 2-pixel margin), BGR with the mask as alpha. DIR/objects.txt lists\n"
      "the names in the order given, one a line (the ranking network's class order).\n\n"
      "  --mesh NAME=MESH      object name and mesh (PLY, OBJ, STL; millimetres; vertex colours used)\n"
      "  --camera FILE         intrinsics JSON ({\"fx\",\"fy\",\"cx\",\"cy\"} or a BOP scene_camera.json)\n"
      "  --out DIR             output folder (created; existing cut-outs are overwritten)\n"
      "  --views N             views per object (default 200)\n"
      "  --elevation MIN:MAX   degrees above the model's x-y plane (default 0:90), uniform on the sphere\n"
      "  --azimuth MIN:MAX     degrees (default 0:360)\n"
      "  --inplane MIN:MAX     camera roll in degrees (default -45:45)\n"
      "  --distance MIN:MAX    camera to model origin in mm (default 600:1200)\n"
      "  --seed N              random seed (default 1): the same seed gives the same poses\n"
      "  --help                this text\n");
}

bool parsePair(const std::string& s, double& lo, double& hi) {
  char* end = nullptr;
  lo = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != ':') return false;
  const char* b = end + 1;
  hi = std::strtod(b, &end);
  return end != b && *end == '\0' && std::isfinite(lo) && std::isfinite(hi) && hi >= lo;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      help();
      return cli::kOk;
    }
  cli::Args args(argc, argv, {"mesh", "camera", "out", "views", "elevation", "azimuth", "inplane", "distance", "seed"},
                 {});
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (args.all("mesh").empty()) return cli::usageError(kTool, "--mesh NAME=MESH is required");
  for (const char* f : {"camera", "out"})
    if (!args.has(f)) return cli::usageError(kTool, std::string("--") + f + " is required");
  if (!args.positional().empty()) return cli::usageError(kTool, "unexpected argument '" + args.positional()[0] + "'");
  const int views = args.integer("views", 200, 1, 100000);
  const int seed = args.integer("seed", 1, 0, 1 << 30);
  double el[2] = {0, 90}, az[2] = {0, 360}, roll[2] = {-45, 45}, dist[2] = {600, 1200};
  const std::pair<const char*, double*> ranges[] = {
      {"elevation", el}, {"azimuth", az}, {"inplane", roll}, {"distance", dist}};
  for (const auto& r : ranges)
    if (args.has(r.first) && !parsePair(args.get(r.first), r.second[0], r.second[1]))
      return cli::usageError(kTool, std::string("--") + r.first + " wants MIN:MAX, got '" + args.get(r.first) + "'");
  if (el[0] < -90 || el[1] > 90) return cli::usageError(kTool, "--elevation must lie within -90:90");
  if (dist[0] <= 0) return cli::usageError(kTool, "--distance must be positive");
  if (!args.ok()) return cli::usageError(kTool, args.error());

  std::vector<std::pair<std::string, std::string>> meshes;
  for (const std::string& m : args.all("mesh")) {
    const size_t eq = m.find('=');
    if (eq == 0 || eq == std::string::npos || eq + 1 == m.size())
      return cli::usageError(kTool, "--mesh wants NAME=MESH, got '" + m + "'");
    const std::string name = m.substr(0, eq);
    if (name.find_first_of("/\\ \t") != std::string::npos)
      return cli::usageError(kTool, "object name '" + name + "' must not hold slashes or spaces");
    meshes.emplace_back(name, m.substr(eq + 1));
  }

  try {
    const Camera camera = loadCamera(args.get("camera"));
    const fs::path out = args.get("out");
    fs::create_directories(out);
    std::string names;
    for (const auto& m : meshes) names += m.first + "\n";
    const std::vector<char> bytes(names.begin(), names.end());
    writeFileAtomically((out / "objects.txt").string(), {&bytes});

    Renderer renderer;
    std::mt19937 rng(static_cast<unsigned>(seed));
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double kDeg = M_PI / 180.0;
    for (const auto& [name, path] : meshes) {
      const Mesh mesh = loadMesh(path);
      const double radius = mesh.radius();
      if (dist[0] <= radius * 1.02) {
        std::fprintf(stderr, "%s: --distance %.0f is inside %s's bounding sphere (radius %.0f mm)\n", kTool, dist[0],
                     path.c_str(), radius);
        return cli::kUsage;
      }
      fs::create_directories(out / name);
      cli::Progress progress(std::string(kTool) + ": " + name);
      int written = 0;
      for (int i = 0; i < views; ++i) {
        // Uniform on the sphere zone: sin(elevation) uniform between the bounds.
        const double s0 = std::sin(el[0] * kDeg), s1 = std::sin(el[1] * kDeg);
        const double elevation = std::asin(s0 + (s1 - s0) * u01(rng)) / kDeg;
        const double azimuth = az[0] + (az[1] - az[0]) * u01(rng);
        const double inplane = roll[0] + (roll[1] - roll[0]) * u01(rng);
        const double distance = dist[0] + (dist[1] - dist[0]) * u01(rng);
        Pose pose;
        pose.valid = true;
        pose.R = lookAtRotation(elevation, azimuth, inplane);
        pose.t = cv::Vec3d(0, 0, distance);
        const Camera canvas = viewCanvas(camera, radius, distance);
        const RenderedView v = renderer.render(mesh, pose, canvas);
        const cv::Rect box = cv::boundingRect(v.mask);
        if (box.area() < 16) continue;  // seen edge-on or outside the canvas: nothing to paste
        const cv::Rect cut = (box + cv::Size(4, 4) - cv::Point(2, 2)) & cv::Rect(0, 0, v.mask.cols, v.mask.rows);
        cv::Mat bgra;
        std::vector<cv::Mat> ch;
        cv::split(v.colour(cut), ch);
        ch.push_back(v.mask(cut));
        cv::merge(ch, bgra);
        char file[32];
        std::snprintf(file, sizeof file, "%04d.png", i);
        // Plain writes: cut-outs are scratch data, made again from the same seed.
        if (!cv::imwrite((out / name / file).string(), bgra))
          throw std::runtime_error((out / name / file).string() + ": cannot write");
        ++written;
        progress(i + 1, views);
      }
      progress.finish(std::to_string(written) + " cut-outs in " + (out / name).string());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
  return cli::kOk;
}
