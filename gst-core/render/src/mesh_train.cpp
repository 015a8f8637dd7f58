#include "dtt/mesh_train.hpp"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

bool sameIntrinsics(const Camera& a, const Camera& b) {
  auto close = [](double x, double y) { return std::fabs(x - y) <= 1e-6 * std::max(1.0, std::fabs(x)); };
  return close(a.fx, b.fx) && close(a.fy, b.fy) && close(a.cx, b.cx) && close(a.cy, b.cy);
}

}  // namespace

std::optional<Template> meshViewTemplate(const RenderedView& img, const ViewPose& v, cv::Point2d projection,
                                         int object_id, const Params& params, const FeatureParams& features) {
  const cv::Rect bbox = cv::boundingRect(img.mask);
  if (bbox.area() <= 0) return std::nullopt;
  std::optional<Template> t = makeTemplate(img.colour, img.mask, params, features);
  if (!t) return std::nullopt;
  // makeTemplate gives the box relative to the template origin, so the origin is here:
  const cv::Point origin = bbox.tl() - t->box.tl();
  t->object_id = object_id;
  t->view_id = v.viewpoint;
  t->rotation = static_cast<float>(v.inplane);
  t->scale = 1;
  t->pose = v.pose;
  t->anchor = cv::Point2f(static_cast<float>(projection.x - origin.x), static_cast<float>(projection.y - origin.y));
  return t;
}

Camera viewCanvas(const Camera& camera, double radius, double distance) {
  if (!(distance > radius * 1.02)) throw std::invalid_argument("view distance must exceed the object's radius");
  const double f = std::max(camera.fx, camera.fy);
  // Image radius of the bounding sphere (its silhouette cone), plus room for the gradients.
  const double r_img = f * radius / std::sqrt(distance * distance - radius * radius);
  const int half = static_cast<int>(std::ceil(r_img)) + 16;
  const int size = (2 * half + 15) / 16 * 16;
  Camera c = camera;
  c.width = c.height = size;
  c.cx = c.cy = size / 2;
  c.valid = true;
  return c;
}

MeshTrainStats trainFromMesh(Model& model, int object_id, const Mesh& mesh, const Camera& camera,
                             const ViewSampling& sampling, const FeatureParams& features, const ProgressFn& progress,
                             const TrainingViewFn& on_view) {
  if (object_id < 0 || object_id >= static_cast<int>(model.objects.size()))
    throw std::invalid_argument("unknown object id");
  if (mesh.indices.empty()) throw std::invalid_argument("the mesh is empty");
  if (!camera.valid || !(camera.fx > 0) || !(camera.fy > 0)) throw std::invalid_argument("invalid camera intrinsics");
  if (const std::string e = model.params.validate(); !e.empty()) throw std::invalid_argument(e);
  if (model.camera.valid && !sameIntrinsics(model.camera, camera))
    throw std::invalid_argument("the model was learnt with other camera intrinsics");
  const std::vector<ViewPose> views = sampleViews(sampling);
  const double radius = mesh.radius();
  for (double d : sampling.distances)
    if (!(d > radius * 1.02))
      throw std::invalid_argument("distance " + std::to_string(d) + " is inside the object's bounding sphere (radius " +
                                  std::to_string(radius) + ")");
  model.camera = camera;
  model.camera.valid = true;

  Renderer renderer;
  MeshTrainStats st;
  const int total = static_cast<int>(views.size());
  for (const ViewPose& v : views) {
    const Camera canvas = viewCanvas(camera, radius, v.distance);
    auto t0 = Clock::now();
    const RenderedView img = renderer.render(mesh, v.pose, canvas);
    st.render_ms += msSince(t0);
    ++st.views;
    // The model origin lies on the optical axis, so it projects onto the principal point.
    const cv::Point2d projection(canvas.cx, canvas.cy);
    const Template* added = nullptr;
    t0 = Clock::now();
    std::optional<Template> t = meshViewTemplate(img, v, projection, object_id, model.params, features);
    st.template_ms += msSince(t0);
    if (t) {
      const int id = model.addTemplate(std::move(*t));
      added = &model.templates[id];
      ++st.kept;
    }
    if (!added) ++st.rejected_weak;
    if (on_view) on_view(TrainingView{v, img, canvas, projection, added});
    if (progress) progress(st.views, total);
  }
  return st;
}

}  // namespace dtt
