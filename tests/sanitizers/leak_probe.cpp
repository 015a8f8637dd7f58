// Shows that the leak check of the ASan build catches leaks of ours and only those: "none" does what
// every element test does (gst_init, our plugin, a buffer with detections, all freed) and must pass
// with tests/sanitizers/lsan.supp; "engine" and "gst" each forget one object of ours and must fail.
#include "dtt/gst/detection_meta.h"
#include "dtt/model.hpp"

#include <gst/gst.h>

#include <cstdio>
#include <cstring>

namespace {

// A buffer with one detection; freed unless `forget`. Its own frame, so that no pointer to a
// forgotten buffer is left on the stack LeakSanitizer scans at exit.
__attribute__((noinline)) void bufferWithDetection(bool forget) {
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, 64, nullptr);
  DttDetection d{};
  d.object = "part";
  d.width = 10;
  d.height = 10;
  dtt_buffer_add_detection(buf, &d, 640, 480);
  if (!forget) gst_buffer_unref(buf);
}

__attribute__((noinline)) void model(bool forget) {
  auto* m = new dtt::Model();
  m->addObject("part", "");
  if (!forget) delete m;
}

}  // namespace

int main(int argc, char** argv) {
  const char* mode = argc > 1 ? argv[1] : "";
  if (std::strcmp(mode, "none") && std::strcmp(mode, "engine") && std::strcmp(mode, "gst")) {
    std::fprintf(stderr, "usage: leak-probe none|engine|gst\n");
    return 2;
  }
  gst_init(&argc, &argv);
  GstElement* match = gst_element_factory_make("dttmatch", nullptr);
  if (!match) {
    std::fprintf(stderr, "leak-probe: no dttmatch element (GST_PLUGIN_PATH?)\n");
    return 2;
  }
  gst_object_unref(match);
  bufferWithDetection(std::strcmp(mode, "gst") == 0);  // "gst" forgets the buffer and its meta
  model(std::strcmp(mode, "engine") == 0);              // "engine" forgets the model
  std::printf("leak-probe %s: done\n", mode);
  return 0;
}
