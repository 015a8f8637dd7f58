#include "frame_record.hpp"

#include "dtt/detection_json.hpp"
#include "dtt/gst/detections.hpp"

nlohmann::json dttFrameRecord(GstBuffer* buf, guint64 frame, const GstVideoInfo* info) {
  nlohmann::json j;
  j["frame"] = frame;
  j["pts"] = GST_BUFFER_PTS_IS_VALID(buf) ? nlohmann::json(GST_BUFFER_PTS(buf)) : nlohmann::json(nullptr);
  j["width"] = info ? GST_VIDEO_INFO_WIDTH(info) : 0;
  j["height"] = info ? GST_VIDEO_INFO_HEIGHT(info) : 0;
  j["objects"] = nlohmann::json::array();
  for (const DttDetection& d : dtt::gst::dttDetections(buf)) j["objects"].push_back(dtt::toJson(dtt::gst::toRecord(d)));
  return j;
}
