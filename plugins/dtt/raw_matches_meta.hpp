// dttmatch's raw matches, handed in one meta to a dttnms linked right after it: attaching a ROI
// meta per raw match only for dttnms to read most of them back and remove them cost more than the
// suppression itself (about 0.5 us a match, over a hundred matches a frame on clutter). dttnms
// attaches the ROI metas of the matches it keeps. Any other neighbour gets ROI metas as before.
#pragma once

#include "dtt/model.hpp"

#include <gst/gst.h>

#include <memory>
#include <vector>

struct DttRawMatchesMeta {
  GstMeta meta;
  std::shared_ptr<const dtt::Model> model;  // keeps the object names alive
  std::vector<dtt::Match> matches;
  guint width, height;                      // the frame's, for clipping the ROIs
};

GType dtt_raw_matches_meta_api_get_type();

// Attaches the matches to a writable buffer.
void dttAttachRawMatches(GstBuffer* buffer, std::shared_ptr<const dtt::Model> model, std::vector<dtt::Match> matches,
                         guint width, guint height);
// The raw matches meta of `buffer`, or null.
DttRawMatchesMeta* dttFindRawMatches(GstBuffer* buffer);
// Whether `pad`'s peer is the sink pad of a dttnms, which takes the raw matches.
bool dttPeerTakesRawMatches(GstPad* pad);
