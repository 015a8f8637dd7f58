// The shape of a part learnt from an image: the edges refinement fits, the outline that mask
// overlap and overlays use, and the minimal rotated box. Coordinates are the training image's
// pixels with the origin at the rotation centre the templates were warped about, so one
// Similarity2D places all of it (Template::shape_id, Match::placement).
#pragma once

#include "dtt/types.hpp"

#include <string>
#include <vector>

namespace dtt {

struct Model;

// A sub-pixel edge point and its unit normal (the gradient's direction, either sign).
struct EdgePoint {
  float x = 0, y = 0;
  float nx = 1, ny = 0;
  bool silhouette = false;  // on the outline (within 2 px): seen on every instance, unlike texture
};

struct ObjectShape {
  int object_id = -1;
  cv::Point2f origin;                  // where the shape's origin lies in the training image
  std::vector<EdgePoint> edges;        // on and inside the part's outline
  std::vector<cv::Point2f> outline;    // the mask's outer contour, simplified to <= 0.5 px
  cv::RotatedRect rbox;                // minimal-area box of the outline
};

struct ShapeParams {
  double blur_sigma = 1.0;       // Gaussian before the gradients, pixels
  float min_magnitude = 30.0f;   // Sobel magnitude an edge point needs (3x3, on 0..255 grey)
  float spacing = 2.0f;          // at most one edge point per spacing x spacing cell
  int max_points = 1500;
};

// Gradients for edge work: CV_32F Sobel x and y of the grey image after a Gaussian of `sigma`.
void edgeGradients(const cv::Mat& gray, double sigma, cv::Mat& gx, cv::Mat& gy);
// Sobel magnitude (0..255 grey) a frame edge needs to be matched by the 2D and 6D fits.
constexpr float kEdgeMinMagnitude = 12.0f;

// Tukey's biweight of residual r at cutoff c (0 beyond it), and the cutoff both fits use:
// 4.685 robust sigmas (1.4826 x the median absolute residual), clamped to [lo, hi].
double tukeyWeight(double r, double c);
double tukeyCutoff(const std::vector<double>& residuals, double lo, double hi);

// Sub-pixel position of an edge at p along unit normal n: the maximum of |gradient . n| on the
// line within +-radius pixels, parabola-refined. Returns the signed offset along n, or NaN when no
// maximum above `min_magnitude` whose gradient is within ~37 degrees of n exists. `prefer_near`
// takes the maximum nearest 0 instead of the strongest.
float findEdgeAlong(const cv::Mat& gx, const cv::Mat& gy, cv::Point2f p, cv::Vec2f n, float radius,
                    float min_magnitude, bool prefer_near);

// The shape of the part in `image` (8-bit grey or BGR) under `mask` (non-zero = part), with its
// origin at `origin` (image coordinates). Throws std::invalid_argument on an empty mask.
ObjectShape makeObjectShape(const cv::Mat& image, const cv::Mat& mask, cv::Point2f origin,
                            const ShapeParams& params = {});

// The placement a match's template implies (its anchor, rotation and scale); false when the
// template has no shape.
bool templatePlacement(const Model& model, const Match& m, Similarity2D& out);
// The shape's minimal box at `s`.
cv::RotatedRect placeBox(const ObjectShape& shape, const Similarity2D& s);
// The outline at `s`, in frame pixels.
std::vector<cv::Point2f> placeOutline(const ObjectShape& shape, const Similarity2D& s);
// Fills m.placed, m.placement and m.rbox from its template (rbox = box at angle 0 without shape).
void placeMatch(const Model& model, Match& m);

// The part's contour at the match: the shape's outline where the template has a shape,
// otherwise the template's level-0 feature points. Frame pixels.
std::vector<cv::Point2f> matchContour(const Model& model, const Match& m);

// Empty when the shapes fit the model (object ids, template references, finite values),
// otherwise what is wrong.
std::string validateShapes(const Model& model);

}  // namespace dtt
