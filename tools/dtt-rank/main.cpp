// dtt-rank: ranks a model's objects on whole images with the ranking network, one JSON line each.
#include "cli.hpp"

#include "dtt/model.hpp"
#include "dtt/rank.hpp"
#include "dtt/regions.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

namespace {

const char* kTool = "dtt-rank";

void help() {
  std::printf(
      "Usage: dtt-rank --net NET [--model MODEL] [options] IMAGE...\n"
      "Ranks the objects on each image, taken whole as one region, with the ranking network and\n"
      "prints one JSON line per image, best first:\n"
      "  {\"image\": \"a.png\", \"ranking\": [{\"object\": \"duck\", \"score\": 0.91}, ...]}\n"
      "Scores are a softmax over the objects ranked (they sum to 1 before --top-k / --min-score).\n\n"
      "  --net NET             ranker descriptor (.json next to its .onnx; tools/dtt-rank-train)\n"
      "  --model MODEL         rank this model's objects (default: every object the network knows);\n"
      "                        the model's objects the network has no prototype for are named on\n"
      "                        stderr and left out\n"
      "  --objects A,B         rank only these objects\n"
      "  --box X,Y,W,H         rank this region of each image instead (cropped with the network's\n"
      "                        context, as dttrank does for a region-of-interest meta)\n"
      "  --top-k K             print the best K (default 0 = all)\n"
      "  --min-score S         leave out objects scoring under S, 0..1 (default 0)\n"
      "  --timing              add \"ms\": the network's time for the image\n"
      "  -h, --help            this help\n\n"
      "Exit codes: 0 ok, 1 failure (unreadable network, model or image), 2 usage error.\n");
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  size_t a = 0;
  while (a <= s.size()) {
    const size_t b = s.find(',', a);
    const std::string item = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
    if (!item.empty()) out.push_back(item);
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  using namespace dtt;
  cli::Args args(argc, argv, {"net", "model", "objects", "box", "top-k", "min-score"}, {"help", "timing"});
  if (args.has("help")) {
    help();
    return cli::kOk;
  }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (!args.has("net")) return cli::usageError(kTool, "--net is required");
  if (args.positional().empty()) return cli::usageError(kTool, "give at least one image");
  const int top_k = args.integer("top-k", 0, 0, 1000000);
  const double min_score = args.number("min-score", 0, 0, 1);
  cv::Rect box;
  if (args.has("box") && !parseRect(args.get("box"), box))
    return cli::usageError(kTool, "--box wants X,Y,W,H with W and H positive, got '" + args.get("box") + "'");
  if (!args.ok()) return cli::usageError(kTool, args.error());

  std::unique_ptr<Ranker> ranker;
  try {
    ranker = std::make_unique<Ranker>(args.get("net"));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
  const auto& known = ranker->description().objects;
  auto knows = [&](const std::string& o) { return std::find(known.begin(), known.end(), o) != known.end(); };
  std::vector<std::string> objects;
  if (args.has("model")) {
    try {
      const Model model = loadModel(args.get("model"));
      for (const ObjectInfo& o : model.objects) {
        if (knows(o.name))
          objects.push_back(o.name);
        else
          std::fprintf(stderr, "%s: %s: object \"%s\" has no prototype in %s: not ranked\n", kTool,
                       args.get("model").c_str(), o.name.c_str(), args.get("net").c_str());
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", kTool, e.what());
      return cli::kFailure;
    }
    if (objects.empty()) {
      std::fprintf(stderr, "%s: the network knows none of %s's objects\n", kTool, args.get("model").c_str());
      return cli::kFailure;
    }
  }
  if (args.has("objects")) {
    const std::vector<std::string> want = split(args.get("objects"));
    for (const std::string& o : want)
      if (!knows(o)) return cli::usageError(kTool, "--objects: the network has no object \"" + o + "\"");
    if (!objects.empty()) {
      std::vector<std::string> both;
      for (const std::string& o : want)
        if (std::find(objects.begin(), objects.end(), o) != objects.end()) both.push_back(o);
      objects = both;
      if (objects.empty()) return cli::usageError(kTool, "--objects: none of them is in the model");
    } else {
      objects = want;
    }
    if (objects.empty()) return cli::usageError(kTool, "--objects names no object");
  }

  int failures = 0;
  for (const std::string& path : args.positional()) {
    const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    if (img.empty()) {
      std::fprintf(stderr, "%s: %s: cannot read the image (missing or not an image)\n", kTool, path.c_str());
      ++failures;
      continue;
    }
    try {
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<ObjectScore> r = ranker->rank(img, cv::Rect2d(box), objects);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      trimRanking(r, top_k, min_score);
      nlohmann::json arr = nlohmann::json::array();
      for (const ObjectScore& o : r) arr.push_back({{"object", o.object}, {"score", o.score}});
      nlohmann::json line = {{"image", path}, {"ranking", arr}};
      if (args.has("timing")) line["ms"] = ms;
      std::cout << line.dump() << std::endl;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s: %s\n", kTool, path.c_str(), e.what());
      ++failures;
    }
  }
  return failures ? cli::kFailure : cli::kOk;
}
