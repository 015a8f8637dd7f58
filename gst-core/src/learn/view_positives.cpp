#include "dtt/learn/view_positives.hpp"

#include "dtt/pyramid.hpp"
#include "dtt/simd.hpp"

#include <opencv2/imgproc.hpp>

#include <random>

namespace dtt::learn {

std::vector<std::vector<std::vector<uint8_t>>> viewPositives(const Template& t, const cv::Mat& view_in,
                                                             const cv::Mat& mask, cv::Point origin0,
                                                             const Params& params,
                                                             const std::vector<cv::Mat>& backgrounds,
                                                             const JitterOptions& o) {
  cv::Mat view;
  if (view_in.channels() == 1) cv::cvtColor(view_in, view, cv::COLOR_GRAY2BGR);
  else view = view_in;
  std::vector<std::vector<std::vector<uint8_t>>> out(t.levels.size());
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const cv::Point2f centre = cv::Point2f(origin0) + t.anchor;
  for (int k = 0; k < o.samples; ++k) {
    cv::Mat M = cv::getRotationMatrix2D(centre, u(rng) * o.max_rotation, 1.0 + u(rng) * o.max_scale);
    M.at<double>(0, 2) += u(rng) * o.max_shift;
    M.at<double>(1, 2) += u(rng) * o.max_shift;
    cv::Mat img, m;
    cv::warpAffine(view, img, M, view.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    if (!backgrounds.empty() && !mask.empty()) {
      cv::warpAffine(mask, m, M, view.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
      const cv::Mat& bg = backgrounds[rng() % backgrounds.size()];
      if (bg.cols >= img.cols && bg.rows >= img.rows) {
        const cv::Rect crop(static_cast<int>(rng() % (bg.cols - img.cols + 1)), static_cast<int>(rng() % (bg.rows - img.rows + 1)),
                            img.cols, img.rows);
        cv::Mat pasted = bg(crop).clone();
        img.copyTo(pasted, m);
        img = pasted;
      }
    }
    cv::Mat noise(img.size(), CV_16SC3);
    cv::RNG(o.seed * 7919u + static_cast<unsigned>(k)).fill(noise, cv::RNG::NORMAL, 0, o.noise);  // not theRNG(): reproducible
    cv::Mat noisy;
    img.convertTo(noisy, CV_16SC3);
    noisy += noise;
    noisy.convertTo(img, CV_8UC3);
    const auto pyr = buildPyramid(img, params);
    for (size_t l = 0; l < t.levels.size() && l < pyr->levels.size(); ++l) {
      const TemplateLevel& lev = t.levels[l];
      const cv::Mat& s = pyr->levels[l].spread;
      const int T = pyr->levels[l].T, ox = origin0.x >> l, oy = origin0.y >> l;
      std::vector<uint8_t> best(lev.features.size(), 0), v(lev.features.size());
      int best_sum = -1;
      for (int dy = -T; dy <= T; ++dy)
        for (int dx = -T; dx <= T; ++dx) {
          int sum = 0;
          for (size_t i = 0; i < lev.features.size(); ++i) {
            const int x = ox + dx + lev.features[i].x, y = oy + dy + lev.features[i].y;
            v[i] = x >= 0 && y >= 0 && x < s.cols && y < s.rows ? simd::responseOf(lev.features[i].label, s.at<uint8_t>(y, x)) : 0;
            sum += v[i];
          }
          if (sum > best_sum) {
            best_sum = sum;
            best = v;
          }
        }
      out[l].push_back(best);
    }
  }
  return out;
}

}  // namespace dtt::learn
