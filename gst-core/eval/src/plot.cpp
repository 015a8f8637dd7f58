#include "plot.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>

namespace dtt::eval {
namespace {

constexpr int kWidth = 900, kHeight = 600;
constexpr int kLeft = 80, kTop = 50, kPlot = 480;  // square plot area
constexpr int kLegendX = kLeft + kPlot + 30;
const int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Distinct colours (BGR) in the order of the legend.
const cv::Scalar kPalette[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},  {189, 103, 148},
                               {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};

cv::Point toPixel(double recall, double precision) {
  const double r = std::clamp(recall, 0.0, 1.0), p = std::clamp(precision, 0.0, 1.0);
  return {kLeft + static_cast<int>(std::lround(r * kPlot)), kTop + kPlot - static_cast<int>(std::lround(p * kPlot))};
}

void centredText(cv::Mat& img, const std::string& s, cv::Point centre, double scale, int thick = 1) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, kFont, scale, thick, &base);
  cv::putText(img, s, {centre.x - sz.width / 2, centre.y + sz.height / 2}, kFont, scale, {0, 0, 0}, thick,
              cv::LINE_AA);
}

void axes(cv::Mat& img) {
  for (int i = 0; i <= 10; ++i) {
    const double v = i / 10.0;
    const cv::Point x0 = toPixel(v, 0), x1 = toPixel(v, 1), y0 = toPixel(0, v), y1 = toPixel(1, v);
    cv::line(img, x0, x1, {225, 225, 225}, 1);  // grid
    cv::line(img, y0, y1, {225, 225, 225}, 1);
    cv::line(img, x0, x0 + cv::Point(0, 6), {0, 0, 0}, 1);  // ticks
    cv::line(img, y0, y0 - cv::Point(6, 0), {0, 0, 0}, 1);
    if (i % 2 == 0) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "%.1f", v);
      centredText(img, buf, x0 + cv::Point(0, 20), 0.45);
      centredText(img, buf, y0 - cv::Point(28, 0), 0.45);
    }
  }
  cv::rectangle(img, toPixel(0, 1), toPixel(1, 0), {0, 0, 0}, 1);
  centredText(img, "recall", {kLeft + kPlot / 2, kTop + kPlot + 45}, 0.6);
  // The y label is drawn horizontally into a strip and turned a quarter.
  cv::Mat strip(30, 140, CV_8UC3, cv::Scalar(255, 255, 255));
  centredText(strip, "precision", {70, 15}, 0.6);
  cv::Mat turned;
  cv::rotate(strip, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  turned.copyTo(img(cv::Rect(8, kTop + kPlot / 2 - 70, turned.cols, turned.rows)));
}

}  // namespace

cv::Mat plotPrCurves(const std::vector<PlotCurve>& curves, const std::string& title) {
  cv::Mat img(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  axes(img);
  centredText(img, title, {kWidth / 2, 22}, 0.6);
  for (size_t k = 0; k < curves.size(); ++k) {
    const cv::Scalar colour = kPalette[k % (sizeof kPalette / sizeof kPalette[0])];
    const auto& pr = curves[k].pr;
    std::vector<cv::Point> pts;
    if (!pr.empty()) pts.push_back(toPixel(0, pr.front().precision));  // the AuC polygon starts at recall 0
    for (const auto& p : pr) pts.push_back(toPixel(p.recall, p.precision));
    if (pts.size() >= 2) cv::polylines(img, pts, false, colour, 2, cv::LINE_AA);
    // Legend: swatch, name and AuC.
    const int y = kTop + 10 + static_cast<int>(k) * 24;
    cv::line(img, {kLegendX, y}, {kLegendX + 28, y}, colour, 3, cv::LINE_AA);
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s  AuC %.3f", curves[k].name.substr(0, 24).c_str(), curves[k].auc);
    cv::putText(img, buf, {kLegendX + 36, y + 5}, kFont, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  }
  if (curves.empty()) centredText(img, "no object with ground truth", {kLeft + kPlot / 2, kTop + kPlot / 2}, 0.6);
  return img;
}

}  // namespace dtt::eval
