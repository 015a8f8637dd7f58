// The per-frame feature pyramid as a refcounted buffer meta, so that several dttmatch elements
// (behind a tee, say) share one computation.
#pragma once

#include "dtt/pyramid.hpp"

#include <gst/gst.h>
#include <gst/video/video.h>

#include <memory>

struct DttPyramidMeta {
  GstMeta meta;
  std::shared_ptr<const dtt::FeaturePyramid> pyramid;
};

GType dtt_pyramid_meta_api_get_type();
const GstMetaInfo* dtt_pyramid_meta_get_info();

// Attaches `pyramid` to a writable buffer.
void dttAttachPyramid(GstBuffer* buffer, std::shared_ptr<const dtt::FeaturePyramid> pyramid);

// The pyramid of a frame for maps of `params`, as dttgradient and dttmatch need it: one attached
// upstream that fits, else one built here by `builder` (made or remade to fit `params`). With
// `color`, it carries the frame's colour map too, built in the same pass (or added to a shallow
// copy of an attached pyramid that lacks one), except for formats without usable colour (GRAY8,
// odd-sized I420/NV12), whose pyramid has none. `built` (optional) tells whether it was built
// here. Null when the frame cannot be mapped.
std::shared_ptr<const dtt::FeaturePyramid> dttPyramidFor(GstBuffer* buffer, const GstVideoInfo* info,
                                                         const dtt::Params& params, bool color,
                                                         std::unique_ptr<dtt::PyramidBuilder>& builder,
                                                         bool* built = nullptr);
