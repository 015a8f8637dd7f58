// The model: objects, their templates and the parameters they were learnt with.
#pragma once

#include "dtt/cascade.hpp"
#include "dtt/params.hpp"
#include "dtt/shape.hpp"
#include "dtt/types.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

namespace dtt {

// A template's calibrated score: a * score + b (percent, clamped to 0..100), so that one
// threshold means about the same clutter rate for a simple template and for a rich one
// (learn/calibration.hpp). The identity when a model has none.
struct ScoreCalibration {
  float a = 1, b = 0;
  float apply(float score) const { return std::min(100.0f, std::max(0.0f, a * score + b)); }
  // The raw score that calibrates to `calibrated`.
  float invert(float calibrated) const { return (calibrated - b) / a; }
};

struct Model {
  Params params;
  std::vector<ObjectInfo> objects;
  std::vector<Template> templates;
  Camera camera;  // intrinsics the posed templates were rendered with (optional)
  // DTT-OPT cascades (dtt/cascade.hpp), optional; templates in none are matched exhaustively.
  std::vector<Cascade> cascades;
  // Per template (empty = none): calibrated scores.
  std::vector<ScoreCalibration> calibration;
  // Shapes of image-learnt parts (dtt/shape.hpp), referenced by Template::shape_id; optional.
  std::vector<ObjectShape> shapes;

  // Index of the object called `name`, or -1.
  int findObject(const std::string& name) const;
  // The ids of a comma list of names ("ape, can"; spaces around names and empty entries are
  // ignored; an empty list gives no ids, meaning all). False with `error` naming the first name
  // the model lacks.
  bool objectIds(const std::string& names, std::vector<int>& ids, std::string& error) const;
  // Index of the object called `name`, created when missing.
  int addObject(const std::string& name, const std::string& source = "");
  // Appends a template, fixing its id; returns the id. In a calibrated model it gets the identity
  // calibration (learn::calibrateScores recalibrates the whole model).
  int addTemplate(Template t);
  int templateCount(int object_id) const;
};

// Empty when the calibration is absent or fits the templates; otherwise what is wrong.
std::string validateCalibration(const Model& model);

// Coarse 6D pose of a match: the template's pose turned from the ray the template saw the object
// along onto the ray through where the template's anchor lands in the image (through `camera`,
// the model's camera when null), at the template's distance. Invalid when the template has no
// pose or no camera is known.
Pose estimatePose(const Model& model, const Match& match, const Camera* camera = nullptr);

// Thrown by loadModel/saveModel; what() names the file and says what is wrong.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Model file format version written by this build.
constexpr uint32_t kModelVersion = 1;

// Writes atomically (temporary file in the same folder, fsync, rename). Refuses (ModelError) a
// model whose cascades or calibration do not fit its templates, rather than write a file no
// reader would accept.
void saveModel(const Model& model, const std::string& path);
Model loadModel(const std::string& path);
// The same file in memory: the bytes saveModel writes, and the reader loadModel uses (`name`
// stands for the file in messages). For embedding models and for fuzzing the reader.
std::vector<char> modelBytes(const Model& model, const std::string& name = "model");
Model parseModel(const char* bytes, size_t size, const std::string& name = "model");

// Why `model` is inconsistent (empty when it is not): every cross-reference between its parts
// (objects, pyramid levels, features inside their templates, colour samples, cascades, calibration,
// shapes). loadModel refuses such a file and saveModel such a model, naming the problem.
std::string validateModel(const Model& model);
constexpr size_t kMaxColorSamplesPerTemplate = 4096;

}  // namespace dtt
