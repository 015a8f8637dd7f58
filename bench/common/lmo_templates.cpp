#include "lmo_templates.hpp"

#include "dtt/train.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>

namespace dtt::bench {

void cutLmoTemplates(Model& model, const std::vector<Frame>& frames, int count, const CutView& view) {
  auto usable = [](const GtInstance& g) { return g.visib_fract >= 0.5 && g.box.width >= 16 && g.box.height >= 16; };
  int instances = 0;
  for (const auto& f : frames)
    for (const auto& g : f.gt) instances += usable(g);
  const int views = std::max(1, (count + std::max(1, instances) - 1) / std::max(1, instances) + 1);
  TrainOptions opt;
  opt.features.num_features = 63;  // cv::linemod's limit
  opt.rotations = {-180, 180, 360.0f / views};
  opt.min_difference = 0;
  // The refinement hook sees each kept view just before its template is added, in order.
  struct Pending {
    Template t;
    cv::Mat view;
    cv::Point origin0;
  };
  std::vector<Pending> pending;
  if (view)
    opt.refine = [&](Template& t, const cv::Mat& v, const cv::Mat&, cv::Point origin0) {
      pending.push_back({t, v.clone(), origin0});
    };
  for (const auto& f : frames) {
    const cv::Mat img = cv::imread(f.path, cv::IMREAD_COLOR);
    for (const auto& g : f.gt) {
      if (!usable(g)) continue;
      cv::Mat mask = cv::Mat::zeros(img.size(), CV_8U);
      mask(g.box & cv::Rect(0, 0, img.cols, img.rows)).setTo(255);
      const int obj = model.addObject(std::to_string(g.obj_id));
      const size_t first = model.templates.size();
      pending.clear();
      trainFromImage(model, obj, img, mask, opt);
      for (size_t i = 0; i < pending.size() && first + i < model.templates.size(); ++i)
        view(model.templates[first + i], pending[i].view, pending[i].origin0);
    }
  }
}

}  // namespace dtt::bench
