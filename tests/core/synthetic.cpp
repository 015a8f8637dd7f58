#include "synthetic.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace dtt::test {

std::string dataDir() {
  const char* env = std::getenv("DTT_DATA");
  return env && *env ? std::string(env) : std::string(DTT_DATA_DEFAULT);
}

cv::Mat clutter(cv::Size size, unsigned seed, int channels) {
  cv::RNG rng(seed);
  cv::Mat img(size, CV_8UC(channels));
  rng.fill(img, cv::RNG::NORMAL, cv::Scalar::all(128), cv::Scalar::all(12));
  const int n = std::max(1, size.area() / 6000);
  for (int i = 0; i < n; ++i) {
    const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
    const cv::Scalar col(rng.uniform(60, 200), rng.uniform(60, 200), rng.uniform(60, 200));
    if (i % 3 == 0)
      cv::circle(img, c, rng.uniform(3, 25), col, cv::FILLED, cv::LINE_AA);
    else if (i % 3 == 1)
      cv::line(img, c, c + cv::Point(rng.uniform(-60, 60), rng.uniform(-60, 60)), col, rng.uniform(1, 4), cv::LINE_AA);
    else
      cv::rectangle(img, cv::Rect(c, cv::Size(rng.uniform(4, 30), rng.uniform(4, 30))), col, cv::FILLED);
  }
  return img;
}

namespace {

// Outline in units of half the arrow's length, centred on the origin, pointing right (+x).
const cv::Point2f kOutline[] = {
    {-1.00f, -0.20f}, {-0.80f, -0.20f}, {-0.80f, -0.55f}, {-0.60f, -0.55f},  // barb, top only
    {-0.60f, -0.20f}, {0.15f, -0.20f},  {0.15f, -0.60f},  {1.00f, 0.00f},    // head
    {0.15f, 0.60f},   {0.15f, 0.20f},   {-1.00f, 0.20f}};
const cv::Point2f kHole(0.40f, 0.12f);
constexpr float kHoleRadius = 0.13f;

}  // namespace

cv::Rect drawArrow(cv::Mat& image, cv::Point2f centre, float deg, float scale, float size,
                   cv::Mat* mask) {
  const cv::Matx23d M = cv::getRotationMatrix2D(cv::Point2f(0, 0), deg, scale * size * 0.5);
  auto map = [&](cv::Point2f p) {
    const cv::Vec3d v(p.x, p.y, 1.0);
    const cv::Vec2d q = M * v;
    return cv::Point2f(static_cast<float>(q[0]) + centre.x, static_cast<float>(q[1]) + centre.y);
  };
  // Sub-pixel coordinates (4 fractional bits) so rotated copies are not snapped to the grid.
  constexpr int kShift = 4;
  std::vector<cv::Point> pts;
  for (const cv::Point2f& p : kOutline) {
    const cv::Point2f q = map(p) * static_cast<float>(1 << kShift);
    pts.emplace_back(cvRound(q.x), cvRound(q.y));
  }
  const cv::Point2f hole = map(kHole) * static_cast<float>(1 << kShift);
  const int hole_r = cvRound(kHoleRadius * scale * size * 0.5f * (1 << kShift));
  const std::vector<std::vector<cv::Point>> polys{pts};
  cv::fillPoly(image, polys, cv::Scalar(40, 50, 70), cv::LINE_AA, kShift);
  cv::circle(image, cv::Point(cvRound(hole.x), cvRound(hole.y)), hole_r, cv::Scalar(215, 210, 200),
             cv::FILLED, cv::LINE_AA, kShift);
  cv::Mat m = cv::Mat::zeros(image.size(), CV_8U);
  cv::fillPoly(m, polys, cv::Scalar(255), cv::LINE_8, kShift);
  if (mask) *mask = m;
  return cv::boundingRect(m);
}

TrainView arrowTrainView(float size) {
  const int side = static_cast<int>(size * 1.6f) + 40;
  TrainView v;
  cv::RNG rng(11);
  v.image.create(side, side, CV_8UC3);
  rng.fill(v.image, cv::RNG::NORMAL, cv::Scalar::all(150), cv::Scalar::all(4));
  v.box = drawArrow(v.image, cv::Point2f(side * 0.5f, side * 0.5f), 0, 1, size, &v.mask);
  return v;
}

Model arrowModel(float size, const Range& rotations, const Range& scales,
                 const Params& params, int num_features) {
  Model model;
  model.params = params;
  const int obj = model.addObject("arrow", "synthetic");
  TrainOptions opt;
  opt.rotations = rotations;
  opt.scales = scales;
  opt.features.num_features = num_features;
  const TrainView v = arrowTrainView(size);
  trainFromImage(model, obj, v.image, v.mask, opt);
  return model;
}

float angleDistance(float a, float b) {
  float d = std::fmod(std::fabs(a - b), 360.0f);
  return d > 180 ? 360 - d : d;
}

bool insideImage(const Model& model, const Match& m, cv::Size size) {
  const TemplateLevel& l0 = model.templates.at(m.template_id).levels.at(0);
  return m.x >= 0 && m.y >= 0 && m.x + l0.width <= size.width && m.y + l0.height <= size.height;
}

}  // namespace dtt::test
