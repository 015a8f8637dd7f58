// Which pose does a mesh detection deserve? For every LM-O instance that our engine finds (a
// match of its object at box IoU >= 0.5), the raw matches there give candidate poses: the
// template poses of the best distinct views. This measures how far the best of them lies from
// the truth (the reach of any choice among them) against what each way of choosing gets: the
// template score (what the pipeline keeps), the edge fit after a brief refinement (what
// refinePoseFromStarts compares) and the rendered shading's correlation with the frame.
#include "cli.hpp"
#include "lmo_data.hpp"

#include "dtt/camera_io.hpp"
#include "dtt/eval.hpp"
#include "dtt/matcher.hpp"
#include "dtt/model.hpp"
#include "dtt/pose_refine.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/render.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>

namespace fs = std::filesystem;

namespace {

const char* kTool = "lmo-pose-select";

void help() {
  std::printf(
      "Usage: lmo-pose-select --model FILE [--data DIR] [options]\n"
      "For every LM-O instance our engine finds (a match of its object at box IoU >= 0.5 with its\n"
      "bbox_visib), takes the template poses of the best distinct views matched there and reports,\n"
      "per object, the median rotation error (symmetries aware) of: the best-scoring candidate, the\n"
      "best candidate (the reach of any choice), and the candidate each selector picks: edge fit\n"
      "after a brief refinement (two renderings), rendered shading's correlation with the frame.\n\n"
      "  --model FILE          a model learnt from the LM-O meshes (lmo-bench writes OUT/lmo.dttm)\n"
      "  --data DIR            data root (default $DTT_DATA, else ../shared/data)\n"
      "  --frames N            only the first N frames (default all)\n"
      "  --threshold PCT       matching threshold (default 85, as lmo-bench)\n"
      "  --color-check MIN     colour check (default 0.8, as lmo-bench)\n"
      "  --candidates N        distinct views per instance (default 8)\n"
      "  --separation DEG      candidates differ by at least this rotation (default 15)\n"
      "  --json FILE           also write the figures\n");
}

// Pearson correlation of a and b (CV_32F) over mask; NaN on fewer than 20 pixels or no contrast.
double correlation(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa, mask);
  cv::meanStdDev(b, mb, sb, mask);
  if (cv::countNonZero(mask) < 20 || sa[0] < 1e-6 || sb[0] < 1e-6) return std::nan("");
  const cv::Mat da = a - ma[0], db = b - mb[0];
  return cv::mean(da.mul(db), mask)[0] / (sa[0] * sb[0]);
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// The ways of choosing among the candidates, and the best possible choice.
const char* const kColumns[] = {"score", "fit", "shading", "best"};
constexpr size_t kNumColumns = 4;

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  cli::Args args(argc, argv, {"model", "data", "frames", "threshold", "color-check", "candidates", "separation", "json"},
                 {"help"});
  if (args.has("help")) {
    help();
    return cli::kOk;
  }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (!args.has("model")) return cli::usageError(kTool, "--model is required (lmo-bench writes OUT/lmo.dttm)");
  const int frames = args.integer("frames", 0, 0, 1000000);
  const float threshold = static_cast<float>(args.number("threshold", 85, 1, 100));
  const float color_check = static_cast<float>(args.number("color-check", 0.8, 0, 1));
  const int candidates = args.integer("candidates", 8, 1, 100);
  const double separation = args.number("separation", 15, 0, 180);
  if (!args.ok()) return cli::usageError(kTool, args.error());
  const fs::path lmo = fs::path(bench::dataDir(args.get("data"))) / "lmo";
  const fs::path scene = lmo / "test" / "000002";
  try {
    const auto model = std::make_shared<const Model>(loadModel(args.get("model")));
    const eval::GroundTruth gt = eval::loadBop(scene.string());
    const Camera camera = loadCamera((lmo / "camera.json").string());
    std::vector<Mesh> meshes;  // by object id: the meshes the model was learnt from
    std::map<std::string, int> object_of;
    for (size_t i = 0; i < model->objects.size(); ++i) {
      meshes.push_back(loadMesh(model->objects[i].source));
      object_of[model->objects[i].name] = static_cast<int>(i);
    }
    Renderer renderer;
    const Matcher matcher(model);
    PyramidBuilder builder(model->params);
    builder.setColorMaps(color_check > 0);
    MatchOptions opt;
    opt.threshold = threshold;
    opt.color_check = color_check;
    // Per object, per column: the rotation errors; and the candidates' count, the flips.
    std::map<std::string, std::array<std::vector<double>, kNumColumns>> errors;
    std::map<std::string, int> flips;
    const size_t n_frames = frames > 0 ? std::min<size_t>(frames, gt.frame_files.size()) : gt.frame_files.size();
    cli::Progress progress("frames");
    for (size_t f = 0; f < n_frames; ++f) {
      progress(static_cast<int>(f), static_cast<int>(n_frames));
      const std::string file = gt.frame_files[f];
      const auto inst = gt.images.find(std::to_string(std::stoi(file.substr(0, file.find('.')))));
      if (inst == gt.images.end()) continue;
      const cv::Mat image = cv::imread((scene / "rgb" / file).string());
      if (image.empty()) throw std::runtime_error((scene / "rgb" / file).string() + ": cannot read the image");
      cv::Mat gray, gray_f;
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      gray.convertTo(gray_f, CV_32F);
      std::vector<Match> matches = matcher.match(*builder.build(image), opt);  // best first
      for (const eval::GtInstance& g : inst->second) {
        const auto name = eval::lmoNames().find(g.obj_id);
        if (name == eval::lmoNames().end() || !object_of.count(name->second)) continue;
        const int id = object_of[name->second];
        auto error = [&](const Pose& p) {
          double rot = 0, trans = 0;
          eval::poseErrors(g, p, gt, rot, trans);
          return rot;
        };
        std::vector<Pose> kept;  // best first, each `separation` from the others
        for (const Match& m : matches) {
          if (static_cast<int>(kept.size()) >= candidates) break;
          if (m.object_id != id || eval::iou(cv::Rect2d(m.box), g.box) < 0.5) continue;
          const Pose p = estimatePose(*model, m, &camera);
          if (!p.valid) continue;
          bool distinct = true;
          for (const Pose& k : kept) distinct = distinct && eval::rotationErrorDeg(k.R, p.R) >= separation;
          if (distinct) kept.push_back(p);
        }
        if (kept.empty()) continue;
        double best = 180, fit_best = -1, shading_best = -2;
        size_t by_fit = 0, by_shading = 0;
        PoseRefineOptions brief;  // as refinePoseFromStarts compares its starts
        brief.renders = 2;
        brief.steps = 3;
        for (size_t i = 0; i < kept.size(); ++i) {
          best = std::min(best, error(kept[i]));
          const PoseRefineResult r = refinePose(gray, meshes[id], camera, kept[i], renderer, brief);
          if (r.ok && r.fit > fit_best) {
            fit_best = r.fit;
            by_fit = i;
          }
          const RenderedView view = renderer.render(meshes[id], kept[i], camera);
          cv::Mat shade, inside;
          cv::cvtColor(view.colour, shade, cv::COLOR_BGR2GRAY);
          shade.convertTo(shade, CV_32F);
          cv::erode(view.mask, inside, cv::Mat());  // off the silhouette's mixed pixels
          const double c = correlation(shade, gray_f, inside);
          if (!std::isnan(c) && c > shading_best) {
            shading_best = c;
            by_shading = i;
          }
        }
        auto& e = errors[name->second];
        e[0].push_back(error(kept[0]));
        e[1].push_back(error(kept[by_fit]));
        e[2].push_back(error(kept[by_shading]));
        e[3].push_back(best);
        flips[name->second] += e[0].back() > 150;
      }
    }
    progress.finish(std::to_string(n_frames) + " frames");
    std::printf("| object | instances | %s | %s | %s | %s | best-scoring > 150 deg |\n|---|---:|---:|---:|---:|---:|---:|\n",
                kColumns[0], kColumns[1], kColumns[2], kColumns[3]);
    nlohmann::json j = {{"threshold", threshold}, {"candidates", candidates}, {"separation_deg", separation},
                        {"frames", n_frames}};
    std::array<double, kNumColumns> mean{};
    for (const auto& [object, e] : errors) {
      std::printf("| %s | %zu", object.c_str(), e[0].size());
      for (size_t c = 0; c < kNumColumns; ++c) {
        const double m = median(e[c]);
        mean[c] += m / errors.size();
        std::printf(" | %.1f", m);
        j["objects"][object][kColumns[c]] = m;
      }
      const double flip = static_cast<double>(flips[object]) / e[0].size();
      std::printf(" | %.2f |\n", flip);
      j["objects"][object]["instances"] = e[0].size();
      j["objects"][object]["flips"] = flip;
    }
    std::printf("| mean of the medians |");
    for (size_t c = 0; c < kNumColumns; ++c) {
      std::printf(" | %.1f", mean[c]);
      j["mean"][kColumns[c]] = mean[c];
    }
    std::printf(" | |\n");
    if (args.has("json")) eval::writeFileAtomic(args.get("json"), j.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
  return cli::kOk;
}
