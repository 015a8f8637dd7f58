// dtt-inspect: prints a model's objects, template counts and parameters.
#include "cli.hpp"

#include "dtt/model.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace {

const char* kTool = "dtt-inspect";

void help() {
  std::printf(
      "Usage: dtt-inspect [--json] MODEL\n"
      "Prints the objects of a model, their template counts and DTT-OPT cascades, whether its scores\n"
      "are calibrated, and the model's parameters.\n\n"
      "  --json       print one JSON object: {\"objects\": [{\"name\": ..., \"templates\": N}], ...}\n"
      "  -h, --help   this help\n\n"
      "Exit codes: 0 ok, 1 failure (unreadable or corrupt model), 2 usage error.\n");
}

}  // namespace

int main(int argc, char** argv) {
  dtt::cli::Args args(argc, argv, {}, {"json", "help"});
  if (args.has("help")) { help(); return dtt::cli::kOk; }
  if (!args.ok()) return dtt::cli::usageError(kTool, args.error());
  if (args.positional().size() != 1) return dtt::cli::usageError(kTool, "give exactly one model file");
  try {
    const dtt::Model m = dtt::loadModel(args.positional()[0]);
    nlohmann::json objects = nlohmann::json::array();
    for (size_t i = 0; i < m.objects.size(); ++i) {
      int posed = 0;
      size_t features = 0;
      const int n = m.templateCount(static_cast<int>(i));
      for (const dtt::Template& t : m.templates)
        if (t.object_id == static_cast<int>(i)) {
          posed += t.pose.valid;
          if (!t.levels.empty()) features += t.levels[0].features.size();
        }
      int clusters = 0, in_cascades = 0;
      size_t stages = 0;
      for (const dtt::Cascade& c : m.cascades)
        if (c.object_id == static_cast<int>(i)) {
          ++clusters;
          in_cascades += static_cast<int>(c.members.size());
          stages += c.stages.size();
        }
      objects.push_back({{"name", m.objects[i].name},
                         {"templates", n},
                         {"cascades", clusters},
                         {"templates_in_cascades", in_cascades},
                         {"mean_stages", clusters ? static_cast<double>(stages) / clusters : 0.0},
                         {"posed_templates", posed},
                         {"mean_features", n ? static_cast<double>(features) / n : 0.0},
                         {"source", m.objects[i].source}});
    }
    nlohmann::json j = {{"objects", objects},
                        {"templates", m.templates.size()},
                        {"calibrated", !m.calibration.empty()},
                        {"version", dtt::kModelVersion},
                        {"params",
                         {{"pyramid_T", m.params.T},
                          {"weak_threshold", m.params.weak_threshold},
                          {"strong_threshold", m.params.strong_threshold},
                          {"vote_min", m.params.vote_min},
                          {"blur", m.params.blur_ksize}}}};
    if (m.camera.valid)
      j["camera"] = {{"fx", m.camera.fx}, {"fy", m.camera.fy}, {"cx", m.camera.cx}, {"cy", m.camera.cy},
                     {"width", m.camera.width}, {"height", m.camera.height}};
    if (args.has("json")) {
      std::cout << j.dump() << "\n";
      return dtt::cli::kOk;
    }
    std::printf("model %s: %zu objects, %zu templates\n", args.positional()[0].c_str(), m.objects.size(),
                m.templates.size());
    std::printf("parameters: pyramid T =");
    for (int t : m.params.T) std::printf(" %d", t);
    std::printf(", weak %.1f, strong %.1f, vote %d, blur %d\n", m.params.weak_threshold, m.params.strong_threshold,
                m.params.vote_min, m.params.blur_ksize);
    if (m.camera.valid)
      std::printf("camera: fx %.3f fy %.3f cx %.3f cy %.3f\n", m.camera.fx, m.camera.fy, m.camera.cx, m.camera.cy);
    if (!m.calibration.empty()) std::printf("scores: calibrated per template (DTT-OPT)\n");
    for (const auto& o : objects) {
      std::printf("  %-20s %6d templates (%d posed), %.1f features each, from %s\n",
                  o["name"].get<std::string>().c_str(), o["templates"].get<int>(), o["posed_templates"].get<int>(),
                  o["mean_features"].get<double>(), o["source"].get<std::string>().c_str());
      if (o["cascades"].get<int>() > 0)
        std::printf("  %-20s %6d cascades over %d templates, %.1f stages each\n", "", o["cascades"].get<int>(),
                    o["templates_in_cascades"].get<int>(), o["mean_stages"].get<double>());
    }
    return dtt::cli::kOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kTool, e.what());
    return dtt::cli::kFailure;
  }
}
