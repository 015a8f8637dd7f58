// Triangle meshes read with Assimp (PLY, OBJ, STL, ...), in the file's units (LM-O: millimetres).
#pragma once

#include <opencv2/core.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace dtt {

// Thrown by loadMesh; what() names the file and says what is wrong.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Mesh {
  std::vector<cv::Vec3f> vertices;
  std::vector<cv::Vec3f> normals;   // one per vertex, unit length
  std::vector<cv::Vec3f> colours;   // RGB 0..1 per vertex; empty when the file has none
  std::vector<uint32_t> indices;    // three per triangle
  std::string source;

  bool hasColours() const { return !colours.empty(); }
  size_t triangles() const { return indices.size() / 3; }
  // Largest distance of a vertex from the model origin (the sphere every view fits in).
  double radius() const;
};

// All meshes of the file merged into one, node transforms applied. Throws MeshError when the file
// is missing, unreadable or holds no triangles.
Mesh loadMesh(const std::string& path);

}  // namespace dtt
