// Scoring detections against ground truth: readers for the detection and GT files, the
// matching, and the metrics of docs/EVAL.md (AP, AuC, precision at recall, F1, FPPI, pose errors).
#pragma once

#include "dtt/detection_json.hpp"
#include "dtt/types.hpp"

#include <nlohmann/json.hpp>

#include <iosfwd>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace dtt::eval {

// Every reader error: the message names the file and the line or the field.
class EvalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---- Ground truth -----------------------------------------------------------------------------

enum class GtFormat { Bop, Vot, JsonBoxes };
enum class BoxKind { Visible, Full };  // BOP bbox_visib or bbox_obj

struct GtOptions {
  BoxKind bbox = BoxKind::Visible;
  // Reads a model file's vertices (mesh units) for MSPD and ADD(-S); when set, loadBop reads
  // obj_XXXXXX.ply beside models_info.json through it (dtt-eval passes Assimp's reader).
  std::function<std::vector<cv::Vec3f>(const std::string& path)> read_points;
  std::string names_file;   // BOP obj_id -> name JSON ({"1": "ape", ...}); empty: built-in LM-O names
  std::string models_info;  // BOP models_info.json for symmetries; empty: <scene>/../../models/models_info.json
};

struct GtInstance {
  std::string object;      // name; empty for a VOT target (matches any detection) or before BOP name resolution
  int obj_id = 0;          // BOP object id, 0 otherwise
  cv::Rect2d box;          // x, y, w, h in pixels
  double visib_fract = 1;  // BOP visible fraction, 1 otherwise
  bool difficult = false;  // marked difficult in the file (JSON box list)
  Pose pose;               // BOP cam_R_m2c / cam_t_m2c, or "pose" in the JSON box list
};

// Rigid transforms of a model onto itself (models_info.json), identity included.
struct Symmetries {
  std::vector<cv::Matx33d> R;
  std::vector<cv::Vec3d> t;
};

struct GroundTruth {
  GtFormat format = GtFormat::JsonBoxes;
  std::string source;  // the file the instances came from
  // Image key -> instances. BOP: image id ("3"); VOT: 0-based frame ("0"); JSON: file name or "#frame".
  std::map<std::string, std::vector<GtInstance>> images;
  std::vector<std::string> frame_files;            // BOP: sorted rgb/ file names, for frame-numbered detections
  std::map<int, std::vector<std::string>> aliases;  // BOP: names an obj_id answers to, preferred first
  std::map<int, Symmetries> symmetries;             // BOP: obj_id -> symmetries when models_info has them
  std::map<int, double> diameters;                  // BOP: obj_id -> models_info diameter (mm)
  std::map<int, std::vector<cv::Vec3f>> points;     // BOP: obj_id -> model vertices (<= 2,000), when read
  std::map<std::string, cv::Matx33d> cameras;       // BOP: image key -> cam_K of scene_camera.json
};

GtFormat detectGtFormat(const std::string& path);
GroundTruth loadGroundTruth(const std::string& path, const GtOptions& opts = {});
// The single readers, for callers that know the format.
GroundTruth loadBop(const std::string& scene_dir, const GtOptions& opts = {});
GroundTruth loadVot(const std::string& groundtruth_txt);
GroundTruth loadJsonBoxes(const std::string& file);

// Built-in names of the LM-O objects (1 ape, 5 can, ...).
const std::map<int, std::string>& lmoNames();

// ---- Detections -------------------------------------------------------------------------------

struct FrameDetections {
  int line = 0;         // 1-based line in the file
  std::string image;    // "image" of a dtt-detect line, empty when absent
  long long frame = -1; // "frame" of a dttjson line, -1 when absent
  std::vector<DetectionRecord> detections;
};

struct DetectionsFile {
  std::string path;
  std::vector<FrameDetections> frames;
};

DetectionsFile loadDetections(const std::string& path);
DetectionsFile parseDetections(std::istream& in, const std::string& name);

// ---- Metrics ----------------------------------------------------------------------------------

double iou(const cv::Rect2d& a, const cv::Rect2d& b);
// Angle of R_gt^T R_det in degrees.
double rotationErrorDeg(const cv::Matx33d& R_gt, const cv::Matx33d& R_det);
// Rotation (degrees) and translation (the pose's units) errors of `pose` against instance g,
// against the nearest of g's poses under its model's symmetries when gt has them.
void poseErrors(const GtInstance& g, const Pose& pose, const GroundTruth& gt, double& rot, double& trans);

// One detection after matching.
struct Scored {
  double score = 0;
  bool tp = false;
};

// Precision and recall once every detection with score >= threshold is kept.
struct PrPoint {
  double threshold = 0, precision = 0, recall = 0, f1 = 0;
  int tp = 0, fp = 0;
};

// One point per distinct score, highest first (ties enter together). npos: GT instances that count.
std::vector<PrPoint> prCurve(std::vector<Scored> dets, int npos);
double averagePrecision(const std::vector<PrPoint>& pr);       // all-point interpolated (VOC 2010+)
double areaUnderCurve(const std::vector<PrPoint>& pr);         // trapezoids from (0, p_first)
double precisionAtRecall(const std::vector<PrPoint>& pr, double r);  // max precision at recall >= r, else 0

struct EvalOptions {
  double iou = 0.5;              // threshold of the PR curve, AuC, P@R, F1, FPPI and pose errors
  double difficult_below = 0;    // GT with visib_fract below this is difficult
  std::string object;            // VOT: the target's name; otherwise score only this object
};

struct ObjectMetrics {
  std::string name;
  int gt = 0;          // GT instances that count (difficult ones left out)
  int difficult = 0;   // difficult GT instances
  int detections = 0;  // detections of this object in the scored images
  double ap50 = 0, ap70 = 0, auc = 0, p_at_r50 = 0, p_at_r70 = 0;
  double best_f1 = 0, best_f1_threshold = 0, fppi = 0;
  int pose_pairs = 0;  // true positives with both poses
  double rot_err_median_deg = 0, rot_err_mean_deg = 0, trans_err_median_mm = 0, trans_err_mean_mm = 0;
  // BOP pose metrics over the GT instances that count (a missed instance counts as wrong), with
  // the best-scoring true positive's pose; NaN without model points or cameras. MSPD recall is
  // averaged over thresholds 5, 10, ..., 50 px (BOP 2019's for 640-pixel-wide images); ADD(-S) recall at
  // 0.1 diameter (ADD-S for objects with symmetries).
  double mspd_recall = 0, add_recall = 0;
  double mspd_median_px = 0;  // over the true positives with poses
  bool has_gt() const { return gt > 0; }
  std::vector<PrPoint> pr;  // at EvalOptions::iou
};

struct EvalResult {
  GtFormat format = GtFormat::JsonBoxes;
  double iou = 0.5;
  double difficult_below = 0;
  int images = 0;                      // images scored (those in the detections file)
  bool symmetry_aware = false;         // rotation errors took the models' symmetries into account
  std::vector<ObjectMetrics> objects;  // sorted by name
  ObjectMetrics mean;                  // mean over the objects with GT; counts summed
  std::vector<std::string> warnings;
};

EvalResult evaluate(const GroundTruth& gt, const DetectionsFile& dets, const EvalOptions& opts = {});

// ---- Reports ----------------------------------------------------------------------------------

// The one-line summary: {"objects": {name: {...}}, "mean": {...}, ...}. Undefined values are null.
nlohmann::json summaryJson(const EvalResult& r);
// summary.md, summary.json, metrics.csv, pr_<object>.csv, pr_<object>.png, pr_all.png; each written atomically.
void writeReport(const EvalResult& r, const std::string& dir);
// Writes bytes to path through a temporary file and a rename.
void writeFileAtomic(const std::string& path, const std::string& bytes);

}  // namespace dtt::eval
