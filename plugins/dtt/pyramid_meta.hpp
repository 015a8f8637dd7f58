// The per-frame feature pyramid as a refcounted buffer meta, so that several dttmatch elements
// (behind a tee, say) share one computation.
#pragma once

#include "dtt/pyramid.hpp"

#include <gst/gst.h>

#include <memory>

struct DttPyramidMeta {
  GstMeta meta;
  std::shared_ptr<const dtt::FeaturePyramid> pyramid;
};

GType dtt_pyramid_meta_api_get_type();
const GstMetaInfo* dtt_pyramid_meta_get_info();

// Attaches `pyramid` to a writable buffer.
void dttAttachPyramid(GstBuffer* buffer, std::shared_ptr<const dtt::FeaturePyramid> pyramid);

// A pyramid on `buffer` built with maps that fit `params` for a frame of `size`, or null.
std::shared_ptr<const dtt::FeaturePyramid> dttFindPyramid(GstBuffer* buffer, const dtt::Params& params,
                                                          cv::Size size);
