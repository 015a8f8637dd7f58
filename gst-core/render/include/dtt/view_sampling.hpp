// Viewpoints on a sphere around the object: subdivided icosahedron vertices within an
// elevation/azimuth range, in-plane rotations and distances.
#pragma once

#include "dtt/train.hpp"
#include "dtt/types.hpp"

#include <string>
#include <vector>

namespace dtt {

struct ViewSampling {
  int subdivisions = 2;                 // icosahedron subdivisions (0: 12 vertices, 1: 42, 2: 162, ...)
  float elevation_min = 0, elevation_max = 90;     // degrees above the model's x-y plane
  float azimuth_min = 0, azimuth_max = 360;        // degrees around the model's z axis
  Range inplane{0, 0, 1};               // in-plane rotation of the camera about its axis, degrees
  std::vector<double> distances{1000};  // camera to model origin, mesh units (mm)

  // Empty when valid, else a sentence saying what is wrong.
  std::string validate() const;
};

struct ViewPose {
  int viewpoint = 0;      // index of the sphere point (same for every in-plane angle and distance)
  double elevation = 0, azimuth = 0, inplane = 0, distance = 0;  // degrees, mm
  Pose pose;              // model->camera, the object origin on the optical axis
};

// Unit vectors of the subdivided icosahedron, in a fixed order.
std::vector<cv::Vec3d> icosphere(int subdivisions);

// Rotation model->camera of a camera at `elevation`/`azimuth` (degrees) looking at the origin,
// the model's +z pointing up in the image (its +y at the poles), then rolled by `inplane` degrees
// about the optical axis (positive turns the image content clockwise on screen).
cv::Matx33d lookAtRotation(double elevation, double azimuth, double inplane);

// Every (viewpoint, in-plane, distance) combination, viewpoint-major.
std::vector<ViewPose> sampleViews(const ViewSampling& s);

// Parses "A,B,C" into positive numbers; false on bad text.
bool parseDistances(const std::string& s, std::vector<double>& out);

}  // namespace dtt
