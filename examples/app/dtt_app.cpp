// A minimal app that embeds a dtt pipeline and reads the detections off the buffers with the
// metadata API (dtt/gst/detections.hpp), through an appsink.
//   usage: dtt-example-app MODEL VIDEO
#include "dtt/gst/detections.hpp"

#include <gst/app/gstappsink.h>
#include <gst/gst.h>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL VIDEO\n", argv[0]);
    return 2;
  }
  const std::string desc = std::string("filesrc location=\"") + argv[2] +
                           "\" ! decodebin ! videoconvert ! video/x-raw,format=BGR ! dttgradient model=\"" + argv[1] +
                           "\" ! dttmatch model=\"" + argv[1] + "\" ! dttnms ! appsink name=out sync=false";
  GError* err = nullptr;
  GstElement* pipeline = gst_parse_launch(desc.c_str(), &err);
  if (!pipeline) {
    std::fprintf(stderr, "pipeline: %s\n", err ? err->message : "?");
    return 1;
  }
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "out");
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  int frames = 0, total = 0;
  while (GstSample* sample = gst_app_sink_pull_sample(GST_APP_SINK(sink))) {
    GstBuffer* buf = gst_sample_get_buffer(sample);
    for (const DttDetection& d : dtt::gst::dttDetections(buf)) {
      std::printf("frame %d: %s %.1f%% box %d,%d %dx%d rotation %.0f scale %.2f%s\n", frames, d.object, d.score, d.x,
                  d.y, d.width, d.height, d.rotation, d.scale, d.has_pose ? " (with pose)" : "");
      ++total;
    }
    ++frames;
    gst_sample_unref(sample);
  }
  // pull_sample returns NULL at EOS or on error; tell them apart.
  GstBus* bus = gst_element_get_bus(pipeline);
  int rc = 0;
  if (GstMessage* msg = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    gst_message_parse_error(msg, &err, nullptr);
    std::fprintf(stderr, "error: %s\n", err->message);
    g_error_free(err);
    gst_message_unref(msg);
    rc = 1;
  }
  std::printf("%d frames, %d detections\n", frames, total);
  gst_object_unref(bus);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(pipeline);
  return rc;
}
