// The per-frame feature pyramid as a shared buffer meta, so that several dttmatch elements
// (behind a tee, say) share one computation.
#pragma once

#include "shared_meta.hpp"

#include "dtt/pyramid.hpp"

#include <memory>

// The pyramid meta type ("DttPyramidMetaAPI").
const DttSharedMeta<dtt::FeaturePyramid>& dttPyramidMeta();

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
// The attached pyramid dttPyramidFor would take (the whole frame's, its colour map added as
// there); null when none fits, for the caller to build the maps it needs itself.
std::shared_ptr<const dtt::FeaturePyramid> dttAttachedPyramid(GstBuffer* buffer, const GstVideoInfo* info,
                                                              const dtt::Params& params, bool color);
