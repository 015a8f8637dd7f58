// 6D pose refinement of a mesh detection from the image alone: the mesh rendered at the current
// pose gives 3D points on its occluding contour and on its inner edges (creases and colour
// changes of the rendered shading, lifted through the depth buffer); the frame's edges are searched
// along their 2D normals, and the pose is updated by damped Gauss-Newton on those distances
// (six degrees of freedom, the depth included), re-rendering coarse to fine.
#pragma once

#include "dtt/mesh.hpp"
#include "dtt/model.hpp"
#include "dtt/render.hpp"

namespace dtt {

struct PoseRefineOptions {
  int points = 400;      // silhouette points per rendering, and as many inner edge points
  int renders = 6;       // outer iterations (a rendering each), coarse to fine
  int steps = 10;        // Gauss-Newton steps per rendering at most (5: the ape of LM-O stopped 1.5
                         // degrees short on the rendered-view test)
};

struct PoseRefineResult {
  bool ok = false;
  Pose pose;             // the refined pose (the start when !ok)
  float fit = 0;         // share of the contour points with a frame edge within 1 px at the end
  int renders = 0;
};

// Refines `start` (model -> camera, the mesh's units) on `gray` (CV_8U, the frame `camera`
// describes). Fails (ok = false) on a bad input, a pose behind the camera, a silhouette of fewer
// than 20 points, or a fit that runs away (more than 45 degrees or half the object's radius times
// two from the start).
PoseRefineResult refinePose(const cv::Mat& gray, const Mesh& mesh, const Camera& camera, const Pose& start,
                            Renderer& renderer, const PoseRefineOptions& options = {});

// Several starts for one detection (e.g. the poses of the templates that matched the same place,
// which NMS suppressed): each is refined briefly (two renderings), the best fit is refined in
// full. A template grid's pose is often further off than one refinement's reach; one of its
// neighbours' may not be. The result of the first start when none succeeds.
// Starts for detection `m`: its template's pose (estimatePose) and those of the best other raw
// matches of the same object at the same place (box IoU >= 0.5; the ones NMS suppressed), at
// most `count` in all, best first, each at least `separation_deg` from those before it. Empty
// when `m` has no pose.
std::vector<Pose> poseStarts(const Model& model, const Match& m, const std::vector<Match>& raw, int count,
                             const Camera* camera = nullptr, double separation_deg = 0);

PoseRefineResult refinePoseFromStarts(const cv::Mat& gray, const Mesh& mesh, const Camera& camera,
                                      const std::vector<Pose>& starts, Renderer& renderer,
                                      const PoseRefineOptions& options = {});

}  // namespace dtt
