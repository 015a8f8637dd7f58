#include "dtt/mesh.hpp"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cmath>
#include <sys/stat.h>

namespace dtt {
namespace {

// Appends the meshes under `node`, with the accumulated node transform applied.
void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, Mesh& out, bool& any_colour) {
  const aiMatrix4x4 m = parent * node->mTransformation;
  aiMatrix3x3 nm(m);
  nm.Inverse().Transpose();
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    const aiMesh* am = scene->mMeshes[node->mMeshes[i]];
    const uint32_t base = static_cast<uint32_t>(out.vertices.size());
    const bool colour = am->HasVertexColors(0);
    any_colour |= colour;
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D p = m * am->mVertices[v];
      out.vertices.emplace_back(p.x, p.y, p.z);
      aiVector3D n = am->HasNormals() ? nm * am->mNormals[v] : aiVector3D(0, 0, 1);
      const float len = n.Length();
      if (len > 0 && std::isfinite(len)) n /= len; else n = aiVector3D(0, 0, 1);
      out.normals.emplace_back(n.x, n.y, n.z);
      if (colour) {
        const aiColor4D& c = am->mColors[0][v];
        out.colours.emplace_back(c.r, c.g, c.b);
      } else {
        out.colours.emplace_back(-1.f, -1.f, -1.f);  // resolved once we know whether any mesh has colour
      }
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines left by triangulation
      for (int k = 0; k < 3; ++k) out.indices.push_back(base + face.mIndices[k]);
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], m, out, any_colour);
}

}  // namespace

double Mesh::radius() const {
  double r = 0;
  for (const cv::Vec3f& v : vertices) r = std::max(r, static_cast<double>(cv::norm(v)));
  return r;
}

Mesh loadMesh(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw MeshError(path + ": no such mesh file");
  if (!S_ISREG(st.st_mode)) throw MeshError(path + ": not a regular file");
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_GenSmoothNormals |
                         aiProcess_SortByPType;
  const aiScene* scene = aiImportFile(path.c_str(), flags);
  if (!scene || !scene->mRootNode) {
    const std::string why = aiGetErrorString();
    if (scene) aiReleaseImport(scene);
    throw MeshError(path + ": cannot read the mesh (" + (why.empty() ? "unknown format" : why) + ")");
  }
  Mesh mesh;
  mesh.source = path;
  bool any_colour = false;
  collect(scene, scene->mRootNode, aiMatrix4x4(), mesh, any_colour);
  aiReleaseImport(scene);
  if (mesh.indices.empty()) throw MeshError(path + ": the mesh has no triangles");
  for (const cv::Vec3f& v : mesh.vertices)
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
      throw MeshError(path + ": the mesh has non-finite vertex coordinates");
  if (!any_colour) {
    mesh.colours.clear();
  } else {
    for (cv::Vec3f& c : mesh.colours)
      if (c[0] < 0) c = cv::Vec3f(0.7f, 0.7f, 0.7f);
  }
  return mesh;
}

}  // namespace dtt
