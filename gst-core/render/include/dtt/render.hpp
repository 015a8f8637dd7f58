// Off-screen rendering of a mesh with OSMesa (software, no display, no GPU).
#pragma once

#include "dtt/mesh.hpp"
#include "dtt/types.hpp"

#include <memory>

namespace dtt {

// One rendered view. Pixel (u, v) has its centre at image coordinates (u, v), as in OpenCV.
struct RenderedView {
  cv::Mat colour;  // CV_8UC3 BGR, black background
  cv::Mat depth;   // CV_32F, millimetres along the optical axis (z), 0 on the background
  cv::Mat mask;    // CV_8U, 255 on the object
};

// Renders with a pinhole camera in the OpenCV convention (x right, y down, looking down +z).
// Shading is Lambertian with a light at the camera, times the vertex colour (grey when the mesh
// has none). One Renderer owns one OSMesa context: use it from one thread at a time.
class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders `mesh` posed model->camera by `pose` (t in the mesh's units) into a
  // camera.width x camera.height image. Throws std::invalid_argument on a bad camera/pose and
  // std::runtime_error when OSMesa fails.
  RenderedView render(const Mesh& mesh, const Pose& pose, const Camera& camera);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dtt
