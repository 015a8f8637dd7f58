#include "pyramid_meta.hpp"

#include "video_mat.hpp"

#include "dtt/color.hpp"

const DttSharedMeta<dtt::FeaturePyramid>& dttPyramidMeta() {
  static const DttSharedMeta<dtt::FeaturePyramid> meta("DttPyramidMetaAPI", "DttPyramidMeta");
  return meta;
}

std::shared_ptr<const dtt::FeaturePyramid> dttPyramidFor(GstBuffer* buffer, const GstVideoInfo* info,
                                                         const dtt::Params& params, bool color,
                                                         std::unique_ptr<dtt::PyramidBuilder>& builder, bool* built,
                                                         const cv::Rect& area) {
  const cv::Size size(GST_VIDEO_INFO_WIDTH(info), GST_VIDEO_INFO_HEIGHT(info));
  auto fits = [&](const dtt::FeaturePyramid& p) {
    return p.origin == cv::Point() && p.size() == size && p.params.sameMaps(params);
  };
  // A fitting one with a colour map when that is asked for, else any fitting one.
  std::shared_ptr<const dtt::FeaturePyramid> found =
      color ? dttPyramidMeta().find(buffer, [&](const dtt::FeaturePyramid& p) { return fits(p) && !p.color_map.empty(); })
            : nullptr;
  if (!found) found = dttPyramidMeta().find(buffer, fits);
  if (built) *built = !found;
  if (found && (!color || !found->color_map.empty())) return found;
  DttMappedFrame frame(info, buffer, GST_MAP_READ);
  if (!frame.ok()) return nullptr;
  const cv::Mat bgr = color ? dttColorImage(frame.frame()) : cv::Mat();
  if (found) {
    if (bgr.empty()) return found;  // no colour to add
    auto with_color = std::make_shared<dtt::FeaturePyramid>(*found);  // shares the maps, copies no pixels
    with_color->color_map = dtt::colorMap(bgr);
    return with_color;
  }
  if (!builder || !builder->params().sameMaps(params)) builder = std::make_unique<dtt::PyramidBuilder>(params);
  return builder->build(dttAnalysisImage(frame.frame()), nullptr, bgr, area);
}
