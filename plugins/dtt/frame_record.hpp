// The per-frame JSON record: what dttjson writes as a line and dttpublish sends as a message.
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>
#include <nlohmann/json.hpp>

// {"frame", "pts" (ns or null), "width", "height", "objects": [detection records]}; `info` may
// be null (no caps yet: width and height 0).
nlohmann::json dttFrameRecord(GstBuffer* buf, guint64 frame, const GstVideoInfo* info);
