// Learning an object from its 3D mesh: render every sampled view, make a posed template of each.
#pragma once

#include "dtt/mesh.hpp"
#include "dtt/model.hpp"
#include "dtt/render.hpp"
#include "dtt/train.hpp"
#include "dtt/view_sampling.hpp"

#include <functional>
#include <optional>

namespace dtt {

struct MeshTrainStats {
  int views = 0;          // views rendered
  int kept = 0;           // templates added
  int rejected_weak = 0;  // too few features (or nothing visible)
  double render_ms = 0;   // total time in the renderer
  double template_ms = 0; // total time in feature extraction
};

// One rendered view as training saw it. `origin` is the image point the template's level-0
// origin sits on and `projection` where the model origin projects (both in `view` pixels).
struct TrainingView {
  const ViewPose& view;
  const RenderedView& image;
  const Camera& camera;           // the intrinsics this view was rendered with
  cv::Point2d projection;
  const Template* tpl;            // null when the view gave no template
};
using TrainingViewFn = std::function<void(const TrainingView&)>;

// The template of one rendered view of object `object_id`, as trainFromMesh adds it: `features`
// from the rendering, the view's pose, and the anchor where the model origin projects
// (`projection`, in the rendering's pixels). Nothing when nothing is visible or the view is too weak.
std::optional<Template> meshViewTemplate(const RenderedView& image, const ViewPose& view, cv::Point2d projection,
                                         int object_id, const Params& params, const FeatureParams& features);

// Renders every view of `sampling` with the focal lengths of `camera` (the object centred on a
// canvas just big enough for it), makes a template with `features`, stores its pose and anchor,
// and adds it to `model` under `object_id`. Sets model.camera to `camera` (it must agree with a
// camera the model already has). `on_view` sees each view (e.g. to train another detector on the
// very same images). Throws std::invalid_argument on bad arguments.
MeshTrainStats trainFromMesh(Model& model, int object_id, const Mesh& mesh, const Camera& camera,
                             const ViewSampling& sampling, const FeatureParams& features,
                             const ProgressFn& progress = nullptr, const TrainingViewFn& on_view = nullptr);

// Canvas camera for a view at `distance` of a mesh of `radius`: same focal lengths, principal point
// at the centre of a square canvas (a multiple of 16 pixels) that holds the whole bounding sphere.
Camera viewCanvas(const Camera& camera, double radius, double distance);

}  // namespace dtt
