// Colour check (LINEMOD, Hinterstoisser et al. 2012): a template remembers the colour class at
// points inside the object, and a match keeps its place only when the image agrees at enough of
// them. Gradients ignore colour, so on clutter most false matches fail this check.
#pragma once

#include "dtt/model.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace dtt {

// Colour classes, one bit each: 7 hue sectors (about 51 deg apart) and one for the achromatic
// pixels (low saturation or dark), whose hue is noise.
constexpr int kHueSectors = 7;
constexpr uint8_t kAchromatic = 1u << kHueSectors;

// Class bit of one BGR pixel.
uint8_t colorClass(const cv::Vec3b& bgr);
// The classes a sample of class `c` accepts: its own hue sector and both neighbours (lighting
// and white balance shift hue), or only achromatic for an achromatic sample.
uint8_t acceptedClasses(uint8_t c);

// Per-pixel class bits of a BGR image, OR-ed over a size x size window (the match position and
// the render are a few pixels off). CV_8U, same size. Throws std::invalid_argument unless the
// image is 8-bit BGR.
cv::Mat colorMap(const cv::Mat& bgr, int size = 5);

// Up to `count` colour samples spread over the inside of `mask` (eroded, off the silhouette's
// blended edge), positions relative to `origin` of `bgr`.
std::vector<ColorSample> sampleColors(const cv::Mat& bgr, const cv::Mat& mask, cv::Point origin, int count = 32);

// Fraction (0..1) of the template's samples the map agrees with, the template's level-0 origin
// at (x, y); 1 when the template has no samples (nothing to check), samples off the image
// disagree.
float colorAgreement(const Template& t, const cv::Mat& color_map, int x, int y);

// Drops the matches whose colour agreement is below `min_agreement` (0..1).
void colorCheck(std::vector<Match>& matches, const Model& model, const cv::Mat& color_map, float min_agreement);

}  // namespace dtt
