// Precision/recall plots drawn with OpenCV (axes, ticks, legend), no external plotting tool.
#pragma once

#include "dtt/eval.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

// Internal to libgst-dtt-1.0: hidden, so the shared library does not export it.
#pragma GCC visibility push(hidden)
namespace dtt::eval {

struct PlotCurve {
  std::string name;
  std::vector<PrPoint> pr;
  double auc = 0;  // shown in the legend
};

// A white BGR image: recall on x, precision on y, both 0..1; one coloured polyline per curve.
cv::Mat plotPrCurves(const std::vector<PlotCurve>& curves, const std::string& title);

}  // namespace dtt::eval
#pragma GCC visibility pop
