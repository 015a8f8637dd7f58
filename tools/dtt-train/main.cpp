// dtt-train: learns an object's templates from an image and adds them to a model file.
#include "cli.hpp"

#include "dtt/model.hpp"
#include "dtt/train.hpp"

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <sstream>
#include <sys/stat.h>

namespace {

const char* kTool = "dtt-train";

void help() {
  std::printf(
      "Usage: dtt-train --image IMG (--mask MASK | --auto-mask) --name NAME --output MODEL [options]\n"
      "Learns templates of one object and writes them to MODEL. When MODEL exists, the object is\n"
      "added to it (one model holds many objects) unless --overwrite is given.\n\n"
      "Input:\n"
      "  --image IMG           training image (8-bit grey, colour, or colour with alpha)\n"
      "  --mask MASK           object mask, same size (non-zero = object)\n"
      "  --auto-mask           segment the object from a uniform background (or use IMG's alpha)\n"
      "  --box X,Y,W,H         the object's box: alone, the box is the mask; with --auto-mask, the\n"
      "                        segmentation runs inside the box only\n"
      "  --name NAME           object name\n"
      "Views:\n"
      "  --rotations MIN:MAX:STEP   in-plane rotations in degrees (default 0:0:1)\n"
      "  --scales MIN:MAX:STEP      scales (default 1:1:1)\n"
      "  --features N          features per template (default 63; more than 63 works)\n"
      "  --min-difference PCT  keep a view only if it differs this much from kept ones (default 6)\n"
      "Parameters of a new model (an existing model keeps its own):\n"
      "  --pyramid T0,T1,...   spreading size per pyramid level, 1 to 4 levels (default 4,8)\n"
      "  --weak-threshold G    gradient magnitude for an orientation (default 10)\n"
      "  --strong-threshold G  gradient magnitude for a feature (default 55)\n"
      "  --vote N              3x3 majority vote count, 1..9 (default 5)\n"
      "  --blur K              Gaussian blur kernel before gradients, 0 = none (default 5)\n"
      "Output:\n"
      "  --output MODEL        model file (written atomically)\n"
      "  --overwrite           replace MODEL instead of adding to it\n"
      "  -h, --help            this help\n\n"
      "Exit codes: 0 ok, 1 failure, 2 usage error.\n");
}

bool fileExists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0;
}

bool parsePyramid(const std::string& s, std::vector<int>& T) {
  T.clear();
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, ',')) {
    try {
      size_t used = 0;
      T.push_back(std::stoi(part, &used));
      if (used != part.size()) return false;
    } catch (...) {
      return false;
    }
  }
  return !T.empty();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  cli::Args args(argc, argv,
                 {"image", "mask", "box", "name", "rotations", "scales", "features", "output", "min-difference",
                  "pyramid", "weak-threshold", "strong-threshold", "vote", "blur"},
                 {"auto-mask", "overwrite", "help"});
  if (args.has("help")) { help(); return cli::kOk; }
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (!args.positional().empty()) return cli::usageError(kTool, "unexpected argument '" + args.positional()[0] + "'");
  for (const char* f : {"image", "name", "output"})
    if (!args.has(f)) return cli::usageError(kTool, std::string("--") + f + " is required");
  if (args.has("mask") && (args.has("auto-mask") || args.has("box")))
    return cli::usageError(kTool, "--mask excludes --auto-mask and --box");
  if (!args.has("mask") && !args.has("auto-mask") && !args.has("box"))
    return cli::usageError(kTool, "give --mask, --auto-mask or --box");
  cv::Rect box;
  if (args.has("box")) {
    int x, y, w, h;
    char tail;
    if (std::sscanf(args.get("box").c_str(), "%d,%d,%d,%d%c", &x, &y, &w, &h, &tail) != 4 || w <= 0 || h <= 0 || x < 0 ||
        y < 0)
      return cli::usageError(kTool, "--box must be X,Y,W,H with W, H > 0 and X, Y >= 0");
    box = cv::Rect(x, y, w, h);
  }

  TrainOptions opt;
  if (args.has("rotations") && !Range::parse(args.get("rotations"), opt.rotations))
    return cli::usageError(kTool, "--rotations must be MIN:MAX:STEP with MIN <= MAX and STEP > 0");
  if (args.has("scales") && !Range::parse(args.get("scales"), opt.scales))
    return cli::usageError(kTool, "--scales must be MIN:MAX:STEP with MIN <= MAX and STEP > 0");
  if (opt.scales.min <= 0) return cli::usageError(kTool, "--scales must be positive");
  opt.features.num_features = args.integer("features", 63, 8, 8192);
  opt.min_difference = static_cast<float>(args.number("min-difference", 6, 0, 100));
  Params params;
  if (args.has("pyramid") && !parsePyramid(args.get("pyramid"), params.T))
    return cli::usageError(kTool, "--pyramid must be a comma list of integers, e.g. 4,8");
  params.weak_threshold = static_cast<float>(args.number("weak-threshold", params.weak_threshold, 0, 1e5));
  params.strong_threshold = static_cast<float>(args.number("strong-threshold", params.strong_threshold, 0, 1e5));
  params.vote_min = args.integer("vote", params.vote_min, 1, 9);
  params.blur_ksize = args.integer("blur", params.blur_ksize, 0, 31);
  if (!args.ok()) return cli::usageError(kTool, args.error());
  if (const std::string e = params.validate(); !e.empty()) return cli::usageError(kTool, e);

  const std::string image_path = args.get("image"), output = args.get("output");
  try {
    cv::Mat image = cv::imread(image_path, cv::IMREAD_UNCHANGED);
    if (image.empty()) {
      std::fprintf(stderr, "%s: %s: cannot read the image (missing or not an image)\n", kTool, image_path.c_str());
      return cli::kFailure;
    }
    if (image.depth() != CV_8U) image.convertTo(image, CV_8U, 1.0 / 256);
    cv::Mat mask;
    if (args.has("mask")) {
      const std::string mp = args.get("mask");
      mask = cv::imread(mp, cv::IMREAD_GRAYSCALE);
      if (mask.empty()) {
        std::fprintf(stderr, "%s: %s: cannot read the mask\n", kTool, mp.c_str());
        return cli::kFailure;
      }
      if (mask.size() != image.size()) {
        std::fprintf(stderr, "%s: %s: mask is %dx%d but the image is %dx%d\n", kTool, mp.c_str(), mask.cols,
                     mask.rows, image.cols, image.rows);
        return cli::kFailure;
      }
    } else {
      if (box.area() > 0 && (box & cv::Rect(0, 0, image.cols, image.rows)) != box) {
        std::fprintf(stderr, "%s: --box %s lies outside the %dx%d image %s\n", kTool, args.get("box").c_str(),
                     image.cols, image.rows, image_path.c_str());
        return cli::kFailure;
      }
      const cv::Rect roi = box.area() > 0 ? box : cv::Rect(0, 0, image.cols, image.rows);
      mask = cv::Mat::zeros(image.size(), CV_8U);
      if (!args.has("auto-mask")) {
        mask(roi).setTo(255);
      } else if (image.channels() == 4) {
        cv::Mat alpha;
        cv::extractChannel(image(roi), alpha, 3);
        mask(roi).setTo(255, alpha > 127);
      } else {
        autoMask(image(roi)).copyTo(mask(roi));
      }
    }
    if (cv::countNonZero(mask) == 0) {
      std::fprintf(stderr, "%s: %s: the object mask is empty\n", kTool, image_path.c_str());
      return cli::kFailure;
    }

    Model model;
    const bool append = fileExists(output) && !args.has("overwrite");
    if (append) {
      model = loadModel(output);
      std::fprintf(stderr, "%s: adding to %s (%zu objects, %zu templates)\n", kTool, output.c_str(),
                   model.objects.size(), model.templates.size());
    } else {
      model.params = params;
    }
    const int object_id = model.addObject(args.get("name"), image_path);
    const auto t0 = std::chrono::steady_clock::now();
    cli::Progress progress("training " + args.get("name"));
    const TrainStats st = trainFromImage(model, object_id, image, mask, opt, std::ref(progress));
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char summary[256];
    std::snprintf(summary, sizeof summary, "%d views, %d templates kept, %d too similar, %d too weak, %.2f s",
                  st.generated, st.kept, st.rejected_similar, st.rejected_weak, secs);
    progress.finish(summary);
    if (st.kept == 0) {
      std::fprintf(stderr, "%s: no template could be learnt (too few strong gradients in the object)\n", kTool);
      return cli::kFailure;
    }
    saveModel(model, output);
    std::fprintf(stderr, "%s: wrote %s (%zu objects, %zu templates)\n", kTool, output.c_str(), model.objects.size(),
                 model.templates.size());
    return cli::kOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return cli::kFailure;
  }
}
