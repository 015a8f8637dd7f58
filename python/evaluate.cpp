// gstdtt.evaluate: dtt-eval's scoring (gst-core/eval) of detections against ground truth.
#include "bindings.hpp"
#include "convert.hpp"

#include "dtt/eval.hpp"
#ifdef DTT_HAVE_RENDER
#include "dtt/mesh.hpp"
#endif

#include <pybind11/stl.h>

#include <sstream>

namespace gstdtt {

namespace {

py::dict evaluate(const py::handle& gt_obj, const py::handle& detections_obj, double iou, double difficult_below,
                  const std::string& bbox, const py::object& names, const py::object& models_info,
                  const py::object& object, const py::object& out) {
  using namespace dtt;
  if (!(iou >= 1e-6 && iou <= 1)) valueError("iou must be in (0, 1]");
  if (!(difficult_below >= 0 && difficult_below <= 1)) valueError("difficult_below must be 0..1");
  eval::EvalOptions eo;
  eo.iou = iou;
  eo.difficult_below = difficult_below;
  if (!object.is_none()) {
    if (!py::isinstance<py::str>(object)) typeError("object must be a str");
    eo.object = object.cast<std::string>();
  }
  eval::GtOptions go;
  if (bbox == "visib") go.bbox = eval::BoxKind::Visible;
  else if (bbox == "obj") go.bbox = eval::BoxKind::Full;
  else valueError("bbox must be 'visib' or 'obj', got '" + bbox + "'");
  if (!names.is_none()) {
    go.names_file = pathArg(names, "names");
    requireExists(go.names_file);
  }
  if (!models_info.is_none()) {
    go.models_info = pathArg(models_info, "models_info");
    requireExists(go.models_info);
  }
#ifdef DTT_HAVE_RENDER
  // As dtt-eval: the BOP models beside models_info.json give MSPD and ADD(-S).
  go.read_points = [](const std::string& ply) { return dtt::loadMesh(ply).vertices; };
#endif
  const std::string gt_path = pathArg(gt_obj, "gt");
  requireExists(gt_path);

  // Detections: a JSON-lines file (dtt-detect's output, the dttjson element's), or the lines
  // themselves as dicts ({"image": ..., "detections": [...]}), read by the same reader.
  std::string det_path, det_text;
  const bool from_file = py::isinstance<py::str>(detections_obj) || py::hasattr(detections_obj, "__fspath__");
  if (from_file) {
    det_path = pathArg(detections_obj, "detections");
    requireExists(det_path);
  } else {
    if (py::isinstance<py::dict>(detections_obj) || !py::isinstance<py::iterable>(detections_obj))
      typeError("detections must be a path or a list of dicts, one per image: {'image': ..., 'detections': [...]}");
    for (const py::handle& line : detections_obj) {
      if (!py::isinstance<py::dict>(line))
        typeError("detections must hold dicts, one per image: {'image': ..., 'detections': [...]}");
      det_text += fromPython(line, "detections").dump() + "\n";
    }
  }
  std::string out_dir;
  if (!out.is_none()) out_dir = pathArg(out, "out");

  nlohmann::json summary;
  std::vector<std::string> warnings;
  {
    py::gil_scoped_release nogil;
    const eval::GroundTruth gt = eval::loadGroundTruth(gt_path, go);
    eval::DetectionsFile dets;
    if (from_file) {
      dets = eval::loadDetections(det_path);
    } else {
      std::istringstream in(det_text);
      dets = eval::parseDetections(in, "detections");
    }
    const eval::EvalResult res = eval::evaluate(gt, dets, eo);
    if (!out_dir.empty()) eval::writeReport(res, out_dir);
    summary = eval::summaryJson(res);
    warnings = res.warnings;
  }
  py::dict d = toPython(summary).cast<py::dict>();
  d["warnings"] = py::cast(warnings);
  return d;
}

}  // namespace

void defineEvaluate(py::module_& m) {
  m.def("evaluate", &evaluate, py::arg("gt"), py::arg("detections"), py::kw_only(), py::arg("iou") = 0.5,
        py::arg("difficult_below") = 0.0, py::arg("bbox") = "visib", py::arg("names") = py::none(),
        py::arg("models_info") = py::none(), py::arg("object") = py::none(), py::arg("out") = py::none(), R"doc(
evaluate(gt, detections, *, iou=0.5, difficult_below=0.0, bbox='visib', names=None,
         models_info=None, object=None, out=None) -> dict

Scores detections against ground truth as dtt-eval does (docs/EVAL.md) and returns its JSON
summary as a dict: {'objects': {name: metrics}, 'mean': metrics, 'images', 'iou',
'difficult_below', 'gt_format', 'symmetry_aware', 'warnings': [str]}, where metrics holds
ap50, ap70, auc, p_at_r50, p_at_r70, best_f1, fppi, gt, detections, the pose errors... (None
where undefined). Only the images in the detections are scored.

gt: a BOP scene folder (or its scene_gt.json), a VOT groundtruth.txt, or a JSON box list file.
detections: a JSON-lines file (dtt-detect's output) or a list of dicts, one per image, such as
{'image': 'rgb/000003.png', 'detections': model.detect(frame)}. iou: the PR curve's IoU
threshold; difficult_below: GT less visible than this is difficult; bbox: BOP's 'visib' or
'obj' boxes; names: BOP obj_id -> name JSON file; models_info: BOP models_info.json; object:
score only this object (VOT: the target's name); out: also write dtt-eval's report folder.
Raises EvalError naming the file and the line or field at fault.
)doc");
}

}  // namespace gstdtt
