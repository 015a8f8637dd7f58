#include "pyramid_meta.hpp"

#include "video_mat.hpp"

#include "dtt/color.hpp"

#include <gst/video/video.h>

#include <new>

namespace {

gboolean metaInit(GstMeta* meta, gpointer, GstBuffer*) {
  new (&reinterpret_cast<DttPyramidMeta*>(meta)->pyramid) std::shared_ptr<const dtt::FeaturePyramid>();
  return TRUE;
}

void metaFree(GstMeta* meta, GstBuffer*) {
  using Ptr = std::shared_ptr<const dtt::FeaturePyramid>;
  reinterpret_cast<DttPyramidMeta*>(meta)->pyramid.~Ptr();
}

// Kept on whole-buffer copies (the pixels are the same); dropped on scaling and any other
// transform, since the maps would no longer fit the pixels.
gboolean metaTransform(GstBuffer* dest, GstMeta* meta, GstBuffer*, GQuark type, gpointer data) {
  if (GST_META_TRANSFORM_IS_COPY(type)) {
    const auto* copy = static_cast<GstMetaTransformCopy*>(data);
    if (copy->region) return TRUE;  // part of the buffer: the maps do not describe it
    dttAttachPyramid(dest, reinterpret_cast<DttPyramidMeta*>(meta)->pyramid);
    return TRUE;
  }
  if (type == gst_video_meta_transform_scale_get_quark()) return TRUE;  // dropped on purpose
  return FALSE;
}

}  // namespace

GType dtt_pyramid_meta_api_get_type() {
  static GType type = 0;
  static const gchar* tags[] = {GST_META_TAG_VIDEO_STR, GST_META_TAG_VIDEO_SIZE_STR,
                                GST_META_TAG_VIDEO_ORIENTATION_STR, GST_META_TAG_VIDEO_COLORSPACE_STR, nullptr};
  if (g_once_init_enter(&type)) {
    GType t = gst_meta_api_type_register("DttPyramidMetaAPI", tags);
    g_once_init_leave(&type, t);
  }
  return type;
}

const GstMetaInfo* dtt_pyramid_meta_get_info() {
  static const GstMetaInfo* info = nullptr;
  if (g_once_init_enter(&info)) {
    const GstMetaInfo* i = gst_meta_register(dtt_pyramid_meta_api_get_type(), "DttPyramidMeta", sizeof(DttPyramidMeta),
                                             metaInit, metaFree, metaTransform);
    g_once_init_leave(&info, i);
  }
  return info;
}

void dttAttachPyramid(GstBuffer* buffer, std::shared_ptr<const dtt::FeaturePyramid> pyramid) {
  auto* meta = reinterpret_cast<DttPyramidMeta*>(gst_buffer_add_meta(buffer, dtt_pyramid_meta_get_info(), nullptr));
  if (meta) meta->pyramid = std::move(pyramid);
}

std::shared_ptr<const dtt::FeaturePyramid> dttPyramidFor(GstBuffer* buffer, const GstVideoInfo* info,
                                                         const dtt::Params& params, bool color,
                                                         std::unique_ptr<dtt::PyramidBuilder>& builder, bool* built) {
  const cv::Size size(GST_VIDEO_INFO_WIDTH(info), GST_VIDEO_INFO_HEIGHT(info));
  std::shared_ptr<const dtt::FeaturePyramid> found;
  gpointer state = nullptr;
  while (GstMeta* m = gst_buffer_iterate_meta_filtered(buffer, &state, dtt_pyramid_meta_api_get_type())) {
    const auto& p = reinterpret_cast<DttPyramidMeta*>(m)->pyramid;
    if (!p || p->size() != size || !p->params.sameMaps(params)) continue;
    found = p;
    if (!color || !p->color_map.empty()) break;  // else look on for one with a colour map
  }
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
  return builder->build(dttAnalysisImage(frame.frame()), nullptr, bgr);
}
