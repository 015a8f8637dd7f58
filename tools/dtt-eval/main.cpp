// dtt-eval: scores detection JSON lines against BOP, VOT or JSON-box ground truth (docs/EVAL.md).
#include "cli.hpp"
#include "dtt/eval.hpp"
#ifdef DTT_HAVE_MESHES
#include "dtt/mesh.hpp"
#endif

#include <cstdio>
#include <exception>
#include <iostream>

namespace {

const char* kUsageText =
    "Usage: dtt-eval --gt DIR_OR_FILE --detections FILE.jsonl [options]\n"
    "\n"
    "Scores detections (JSON lines from dtt-detect or the dttjson element) against ground truth and\n"
    "prints one JSON summary line on stdout. Only images present in the detections file are scored.\n"
    "\n"
    "Ground truth (format detected from the path):\n"
    "  BOP scene folder (scene_gt.json + scene_gt_info.json), or either file in it\n"
    "  VOT groundtruth.txt (or its folder): one box or polygon a frame\n"
    "  JSON box list: {\"images\": [{\"image\": \"a.png\", \"objects\": [{\"object\": \"part\",\n"
    "                  \"box\": [x, y, w, h], \"difficult\": false}]}]}\n"
    "\n"
    "Options:\n"
    "  --gt PATH               ground truth (required)\n"
    "  --detections FILE       detection JSON lines (required)\n"
    "  --iou T                 IoU threshold of the PR curve, AuC, P@R, F1, FPPI, pose errors (0.5);\n"
    "                          AP is always given at 0.5 (ap50) and 0.7 (ap70)\n"
    "  --difficult-below F     GT with visible fraction < F is difficult: neither miss nor FP (0: off)\n"
    "  --bbox visib|obj        BOP box to score against: bbox_visib (default) or bbox_obj\n"
    "  --names FILE            BOP obj_id -> name JSON ({\"1\": \"ape\"}); default: LM-O names\n"
    "                          (1 ape, 5 can, 6 cat, 8 driller, 9 duck, 10 eggbox, 11 glue, 12 holepuncher);\n"
    "                          obj_000001 and 1 are always accepted too\n"
    "  --models-info FILE      BOP models_info.json for symmetric rotation errors, and with the\n"
    "                          obj_XXXXXX.ply beside it MSPD and ADD(-S) recall (default: the\n"
    "                          scene's ../../models/models_info.json)\n"
    "                          (default: SCENE/../../models/models_info.json when present)\n"
    "  --object NAME           VOT: the target's name (default: any detection); others: score only NAME\n"
    "  --out DIR               also write summary.md, summary.json, metrics.csv, pr_*.csv, pr_*.png\n"
    "  --quiet                 no warnings on stderr\n"
    "  -h, --help              this text\n"
    "\n"
    "Exit status: 0 ok, 1 failure (bad or unreadable input), 2 usage error.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  cli::Args args(argc, argv,
                 {"gt", "detections", "iou", "difficult-below", "bbox", "names", "models-info", "object", "out"},
                 {"help", "quiet"});
  if (!args.ok()) return cli::usageError("dtt-eval", args.error());
  if (args.has("help")) {
    std::fputs(kUsageText, stdout);
    return cli::kOk;
  }
  if (!args.positional().empty()) return cli::usageError("dtt-eval", "unexpected argument '" + args.positional()[0] + "'");
  if (!args.has("gt")) return cli::usageError("dtt-eval", "--gt is required");
  if (!args.has("detections")) return cli::usageError("dtt-eval", "--detections is required");

  eval::EvalOptions eo;
  eo.iou = args.number("iou", 0.5, 1e-6, 1.0);
  eo.difficult_below = args.number("difficult-below", 0.0, 0.0, 1.0);
  eo.object = args.get("object");
  eval::GtOptions go;
  const std::string bbox = args.get("bbox", "visib");
  if (bbox == "visib") go.bbox = eval::BoxKind::Visible;
  else if (bbox == "obj") go.bbox = eval::BoxKind::Full;
  else return cli::usageError("dtt-eval", "--bbox must be 'visib' or 'obj' (got '" + bbox + "')");
  go.names_file = args.get("names");
  go.models_info = args.get("models-info");
#ifdef DTT_HAVE_MESHES
  // BOP models beside models_info.json give MSPD and ADD(-S).
  go.read_points = [](const std::string& ply) { return dtt::loadMesh(ply).vertices; };
#endif
  if (!args.ok()) return cli::usageError("dtt-eval", args.error());

  try {
    const eval::GroundTruth gt = eval::loadGroundTruth(args.get("gt"), go);
    const eval::DetectionsFile dets = eval::loadDetections(args.get("detections"));
    const eval::EvalResult res = eval::evaluate(gt, dets, eo);
    if (!args.has("quiet"))
      for (const auto& w : res.warnings) std::fprintf(stderr, "dtt-eval: warning: %s\n", w.c_str());
    if (args.has("out")) eval::writeReport(res, args.get("out"));
    std::cout << eval::summaryJson(res).dump() << std::endl;
    return std::cout ? cli::kOk : cli::kFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dtt-eval: %s\n", e.what());
    return cli::kFailure;
  }
}
