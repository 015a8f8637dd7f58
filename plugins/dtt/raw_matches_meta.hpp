// dttmatch's raw matches, handed in one meta to a dttnms linked right after it: attaching a ROI
// meta per raw match only for dttnms to read most of them back and remove them cost more than the
// suppression itself (about 0.5 us a match, over a hundred matches a frame on clutter). dttnms
// attaches the ROI metas of the matches it keeps. Any other neighbour gets ROI metas as before.
#pragma once

#include "shared_meta.hpp"

#include "dtt/model.hpp"

#include <memory>
#include <vector>

struct DttRawMatches {
  std::shared_ptr<const dtt::Model> model;  // keeps the object names alive
  std::vector<dtt::Match> matches;
  guint width = 0, height = 0;              // the frame's, for clipping the ROIs
  bool contour = false;                     // attach the contours (dttmatch contour=true)
};

// The raw matches meta type ("DttRawMatchesMetaAPI").
const DttSharedMeta<DttRawMatches>& dttRawMatchesMeta();

// Whether `pad`'s peer is the sink pad of a dttnms, which takes the raw matches.
bool dttPeerTakesRawMatches(GstPad* pad);
