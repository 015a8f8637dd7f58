#include "pyramid_meta.hpp"

#include "video_mat.hpp"

#include "dtt/color.hpp"

const DttSharedMeta<dtt::FeaturePyramid>& dttPyramidMeta() {
  static const DttSharedMeta<dtt::FeaturePyramid> meta("DttPyramidMetaAPI", "DttPyramidMeta");
  return meta;
}

namespace {

// A fitting attached pyramid (the whole frame's), one with a colour map when that is asked for
// if there is one; null when none fits.
std::shared_ptr<const dtt::FeaturePyramid> findFitting(GstBuffer* buffer, const GstVideoInfo* info,
                                                       const dtt::Params& params, bool color) {
  const cv::Size size(GST_VIDEO_INFO_WIDTH(info), GST_VIDEO_INFO_HEIGHT(info));
  auto fits = [&](const dtt::FeaturePyramid& p) {
    return p.origin == cv::Point() && p.size() == size && p.params.sameMaps(params);
  };
  // A fitting one with a colour map when that is asked for, else any fitting one.
  std::shared_ptr<const dtt::FeaturePyramid> found =
      color ? dttPyramidMeta().find(buffer, [&](const dtt::FeaturePyramid& p) { return fits(p) && !p.color_map.empty(); })
            : nullptr;
  if (!found) found = dttPyramidMeta().find(buffer, fits);
  return found;
}

// `found` with the frame's colour map added (a shallow copy), when it lacks one and the frame
// has colour. The copy shares the maps' blocks: it must not outlive the buffer meta that keeps
// the builder from refilling them (it lives for one transform call).
std::shared_ptr<const dtt::FeaturePyramid> withColor(std::shared_ptr<const dtt::FeaturePyramid> found,
                                                     const cv::Mat& bgr) {
  if (bgr.empty() || !found->color_map.empty()) return found;
  auto with_color = std::make_shared<dtt::FeaturePyramid>(*found);  // shares the maps, copies no pixels
  with_color->color_map = dtt::colorMap(bgr);
  return with_color;
}

}  // namespace

std::shared_ptr<const dtt::FeaturePyramid> dttAttachedPyramid(GstBuffer* buffer, const GstVideoInfo* info,
                                                              const dtt::Params& params, bool color) {
  std::shared_ptr<const dtt::FeaturePyramid> found = findFitting(buffer, info, params, color);
  if (!found || !color || !found->color_map.empty()) return found;
  DttMappedFrame frame(info, buffer, GST_MAP_READ);
  return frame.ok() ? withColor(found, dttColorImage(frame.frame())) : found;
}

std::shared_ptr<const dtt::FeaturePyramid> dttPyramidFor(GstBuffer* buffer, const GstVideoInfo* info,
                                                         const dtt::Params& params, bool color,
                                                         std::unique_ptr<dtt::PyramidBuilder>& builder, bool* built) {
  std::shared_ptr<const dtt::FeaturePyramid> found = findFitting(buffer, info, params, color);
  if (built) *built = !found;
  if (found && (!color || !found->color_map.empty())) return found;
  DttMappedFrame frame(info, buffer, GST_MAP_READ);
  if (!frame.ok()) return nullptr;
  const cv::Mat bgr = color ? dttColorImage(frame.frame()) : cv::Mat();
  if (found) return withColor(found, bgr);
  if (!builder || !builder->params().sameMaps(params)) builder = std::make_unique<dtt::PyramidBuilder>(params);
  return builder->build(dttAnalysisImage(frame.frame()), nullptr, bgr);
}
