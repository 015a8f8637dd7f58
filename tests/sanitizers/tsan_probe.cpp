// Shows that the ThreadSanitizer build sees races through GStreamer's threads and only real ones:
// a pad probe in the streaming thread counts buffers in a plain int. "racy" reads the count while
// the pipeline runs and must be reported; "clean" reads it after EOS and the state change to NULL
// (which joins the streaming thread) and must pass, through tests/sanitizers/tsan_glib_sync.cpp.
#include <gst/gst.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <cstring>
#include <thread>

namespace {
int g_buffers = 0;  // the streaming thread's count, deliberately unguarded

GstPadProbeReturn countBuffer(GstPad*, GstPadProbeInfo*, gpointer) {
  ++g_buffers;
  return GST_PAD_PROBE_OK;
}
}  // namespace

int main(int argc, char** argv) {
  const bool racy = argc > 1 && std::strcmp(argv[1], "racy") == 0;
  if (argc < 2 || (!racy && std::strcmp(argv[1], "clean") != 0)) {
    std::fprintf(stderr, "usage: tsan-probe clean|racy\n");
    return 2;
  }
  // Only GStreamer's core elements: scanning every installed plugin in this process would run
  // other libraries' constructors under TSan (OpenNI2, DirectFB), whose own bugs it reports.
  char dir[] = "/tmp/dtt-tsan-probe.XXXXXX";
  if (!mkdtemp(dir)) return 2;
  const std::string core = std::string(dir) + "/libgstcoreelements.so";
  if (symlink(GST_PLUGINS_DIR "/libgstcoreelements.so", core.c_str()) != 0) return 2;
  setenv("GST_PLUGIN_SYSTEM_PATH_1_0", dir, 1);
  setenv("GST_PLUGIN_PATH_1_0", "", 1);
  setenv("GST_PLUGIN_PATH", "", 1);
  setenv("GST_REGISTRY_1_0", (std::string(dir) + "/registry.bin").c_str(), 1);
  gst_init(&argc, &argv);
  GstElement* pipe = gst_parse_launch("fakesrc num-buffers=30 sizetype=fixed sizemax=64 ! fakesink name=s", nullptr);
  if (!pipe) return 2;
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipe), "s");
  GstPad* pad = gst_element_get_static_pad(sink, "sink");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, countBuffer, nullptr, nullptr);
  gst_object_unref(pad);
  gst_object_unref(sink);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  int seen = 0;
  if (racy)
    for (int i = 0; i < 200 && seen < 30; ++i) {
      seen = g_buffers;  // races with countBuffer
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 10 * GST_SECOND,
                                             static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  if (m) gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  unlink((std::string(dir) + "/registry.bin").c_str());
  unlink(core.c_str());
  rmdir(dir);
  std::printf("tsan-probe: %d buffers (read during the run: %d)\n", g_buffers, seen);
  return g_buffers == 30 ? 0 : 1;
}
