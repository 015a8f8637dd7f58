// What dttlearn did with a frame, for a dttoverlay further down to draw: the region it learnt
// from and the object's live template count. Internal to the plugin; apps get the same facts
// from dttlearn's element messages.
#pragma once

#include "shared_meta.hpp"

#include <opencv2/core.hpp>

#include <string>

struct DttLearnStatus {
  std::string object;
  int templates = 0;        // the object's templates after this frame
  bool learning = true;     // learning=true
  bool kept = false;        // this frame gave a new template
  float difference = 100;   // percent from the closest kept template (when a region was seen)
  bool has_region = false;
  cv::Rect region;          // where the object was taken from
};

const DttSharedMeta<DttLearnStatus>& dttLearnMeta();
