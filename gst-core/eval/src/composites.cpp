#include "dtt/composites.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include <cmath>
#include <random>
#include <stdexcept>

namespace dtt::eval {
namespace {

// The 2x3 affine of a similarity acting on image coordinates about `origin`.
cv::Mat affineOf(const Similarity2D& s, cv::Point2f origin) {
  const double r = s.angle * CV_PI / 180.0, a = s.scale * std::cos(r), b = s.scale * std::sin(r);
  cv::Mat M = (cv::Mat_<double>(2, 3) << a, b, 0, -b, a, 0);
  M.at<double>(0, 2) = s.x - (a * origin.x + b * origin.y);
  M.at<double>(1, 2) = s.y - (-b * origin.x + a * origin.y);
  return M;
}

}  // namespace

cv::Mat warpPart(const cv::Mat& image, cv::Point2f origin, const Similarity2D& truth, cv::Size size) {
  cv::Mat out;
  cv::warpAffine(image, out, affineOf(truth, origin), size, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
  return out;
}

cv::Mat addNoise(const cv::Mat& image, double sigma, uint64_t seed) {
  if (sigma <= 0) return image.clone();
  cv::RNG rng(seed);
  cv::Mat noise(image.size(), CV_MAKETYPE(CV_32F, image.channels()));
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  cv::Mat f, out;
  image.convertTo(f, CV_32F);
  f += noise;
  f.convertTo(out, image.type());
  return out;
}

cv::Mat emptyBackground(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw std::invalid_argument("emptyBackground: no frames");
  const cv::Size size = frames[0].size();
  std::vector<cv::Mat> covered;
  for (const cv::Mat& f : frames) {
    if (f.size() != size || f.type() != CV_8UC3) throw std::invalid_argument("emptyBackground: frames must be BGR of one size");
    cv::Mat g, local;
    cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
    cv::GaussianBlur(g, local, cv::Size(), 15);
    cv::Mat dark = g < local * 0.75;
    cv::dilate(dark, dark, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(15, 15)));
    covered.push_back(dark);
  }
  cv::Mat out(size, CV_8UC3, cv::Scalar::all(0)), hole(size, CV_8U, cv::Scalar(0));
  std::vector<uint8_t> v;
  v.reserve(frames.size());
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      for (int c = 0; c < 3; ++c) {
        v.clear();
        for (size_t k = 0; k < frames.size(); ++k)
          if (!covered[k].at<uint8_t>(y, x)) v.push_back(frames[k].at<cv::Vec3b>(y, x)[c]);
        if (v.empty()) {
          hole.at<uint8_t>(y, x) = 255;
          continue;
        }
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        out.at<cv::Vec3b>(y, x)[c] = v[v.size() / 2];
      }
  if (cv::countNonZero(hole) > 0) cv::inpaint(out, hole, out, 5, cv::INPAINT_TELEA);
  return out;
}

Pile makePile(const cv::Mat& image, const cv::Mat& mask_in, const ObjectShape& shape, const cv::Mat& background,
              const PileOptions& o) {
  if (image.empty() || image.size() != mask_in.size() || background.empty() || background.type() != CV_8UC3)
    throw std::invalid_argument("makePile: needs a part image with its mask and a BGR background");
  cv::Mat part;
  if (image.channels() == 1) cv::cvtColor(image, part, cv::COLOR_GRAY2BGR);
  else part = image;
  const cv::Mat mask = mask_in > 0;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const cv::Size size = background.size();
  Pile pile;
  cv::Mat canvas = background.clone();
  cv::Mat owner(size, CV_32S, cv::Scalar(-1));  // which part shows at each pixel
  std::vector<double> area;
  const double extent = std::hypot(shape.rbox.size.width, shape.rbox.size.height) * 0.5;
  for (int tries = 0; tries < o.tries && static_cast<int>(pile.parts.size()) < o.parts; ++tries) {
    Similarity2D s;
    s.scale = o.min_scale + (o.max_scale - o.min_scale) * U(rng);
    s.angle = -180.0 + 360.0 * U(rng);
    const double r = extent * s.scale + 2;
    if (2 * r >= size.width || 2 * r >= size.height) continue;
    s.x = r + (size.width - 2 * r) * U(rng);
    s.y = r + (size.height - 2 * r) * U(rng);
    // Centre the part on (x, y): place the shape's box centre there.
    const cv::Point2d c = Similarity2D{0, 0, s.angle, s.scale}.apply(cv::Point2d(shape.rbox.center));
    s.x -= c.x;
    s.y -= c.y;
    cv::Mat M = affineOf(s, shape.origin);
    cv::Mat wmask;
    cv::warpAffine(mask, wmask, M, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    wmask = wmask > 127;
    const double a = cv::countNonZero(wmask);
    if (a < 50) continue;
    // The new part covers some of the earlier ones: each must keep 1 - max_occlusion of itself.
    std::vector<double> lost(pile.parts.size(), 0);
    for (int y = 0; y < size.height; ++y) {
      const uint8_t* m = wmask.ptr<uint8_t>(y);
      const int* ow = owner.ptr<int>(y);
      for (int x = 0; x < size.width; ++x)
        if (m[x] && ow[x] >= 0) lost[ow[x]] += 1;
    }
    bool ok = true;
    for (size_t k = 0; k < pile.parts.size(); ++k)
      if (pile.parts[k].visible * area[k] - lost[k] < (1.0 - o.max_occlusion) * area[k]) { ok = false; break; }
    if (!ok) continue;
    for (size_t k = 0; k < pile.parts.size(); ++k) pile.parts[k].visible -= static_cast<float>(lost[k] / area[k]);
    cv::Mat wpart;
    cv::warpAffine(part, wpart, M, size, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    // Soft edge: the mask warped at half a pixel's blur, so the part blends like a photo.
    cv::Mat alpha;
    cv::warpAffine(mask, alpha, M, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    cv::GaussianBlur(alpha, alpha, cv::Size(3, 3), 0.5);
    for (int y = 0; y < size.height; ++y) {
      const uint8_t* al = alpha.ptr<uint8_t>(y);
      const cv::Vec3b* src = wpart.ptr<cv::Vec3b>(y);
      cv::Vec3b* dst = canvas.ptr<cv::Vec3b>(y);
      for (int x = 0; x < size.width; ++x) {
        if (!al[x]) continue;
        const float w = al[x] / 255.0f;
        for (int ch = 0; ch < 3; ++ch) dst[x][ch] = cv::saturate_cast<uint8_t>(w * src[x][ch] + (1 - w) * dst[x][ch]);
      }
    }
    owner.setTo(static_cast<int>(pile.parts.size()), wmask);
    PilePart p;
    p.placement = s;
    p.rbox = placeBox(shape, s);
    pile.parts.push_back(p);
    area.push_back(a);
  }
  // Lighting: a global gain and a ramp across the frame; then blur and sensor noise.
  const double gain = o.light_min + (o.light_max - o.light_min) * U(rng);
  const double ramp = 0.1 * (2 * U(rng) - 1);
  cv::Mat f;
  canvas.convertTo(f, CV_32FC3);
  for (int x = 0; x < size.width; ++x) {
    const double g = gain * (1 + ramp * (2.0 * x / size.width - 1));
    f.col(x) *= g;
  }
  f.convertTo(canvas, CV_8UC3);
  if (o.blur_sigma > 0) cv::GaussianBlur(canvas, canvas, cv::Size(), o.blur_sigma);
  pile.image = addNoise(canvas, o.noise_sigma, o.seed * 7919 + 1);
  return pile;
}

}  // namespace dtt::eval
