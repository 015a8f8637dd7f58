// Pipeline throughput on VGA frames (the 31 real 640x480 frames of sbm/case5, with the pin
// learnt from its train.png):
//   1. the engine called directly (PyramidBuilder + match + nms), one thread;
//   2. appsrc ! dttgradient ! dttmatch ! dttnms ! fakesink on the same frames: the plugin's overhead;
//   3. the same with a queue between dttgradient and dttmatch (two streaming threads);
//   4. filesrc of an MJPEG/AVI clip ! decodebin ! videoconvert ! the same elements, against
//      the decode-only pipeline.
// Prints one line per measurement (best of --repeat runs), and the plugin overhead also as the
// median of the interleaved runs' own ratios.
//   usage: dtt-bench-pipeline [--passes N] [--repeat N]   (data from $DTT_DATA)
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/train.hpp"

#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <glib/gstdio.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <functional>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// CPU seconds of the whole process (all threads): robust to other load on a shared machine.
double cpuNow() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// Wall and CPU seconds of one run.
struct Timing {
  double wall = 1e30, cpu = 1e30;
  void keepBest(const Timing& o) {
    wall = std::min(wall, o.wall);
    cpu = std::min(cpu, o.cpu);
  }
};

std::string runPipeline(const std::string& desc, const std::vector<cv::Mat>* frames, int passes, Timing* t) {
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(desc.c_str(), &err);
  if (!pipe) return err ? err->message : "parse error";
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipe), "src");
  std::vector<GstBuffer*> bufs;
  if (frames)
    for (const cv::Mat& f : *frames) {
      GstBuffer* b = gst_buffer_new_allocate(nullptr, f.total() * f.elemSize(), nullptr);
      gst_buffer_fill(b, 0, f.data, f.total() * f.elemSize());
      bufs.push_back(b);
    }
  const double t0 = now(), c0 = cpuNow();
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  if (frames) {
    int n = 0;
    for (int p = 0; p < passes; ++p)
      for (GstBuffer* b : bufs) {
        GstBuffer* c = gst_buffer_copy(b);  // shares the memory: no pixel copy
        GST_BUFFER_PTS(c) = gst_util_uint64_scale(n++, GST_SECOND, 30);
        gst_app_src_push_buffer(GST_APP_SRC(src), c);
      }
    gst_app_src_end_of_stream(GST_APP_SRC(src));
  }
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* msg = gst_bus_timed_pop_filtered(bus, 600 * GST_SECOND,
                                               static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  t->wall = now() - t0;
  t->cpu = cpuNow() - c0;
  std::string result;
  if (!msg) result = "timeout";
  else if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    gst_message_parse_error(msg, &err, nullptr);
    result = err->message;
    g_error_free(err);
  }
  if (msg) gst_message_unref(msg);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  for (GstBuffer* b : bufs) gst_buffer_unref(b);
  if (src) gst_object_unref(src);
  gst_object_unref(pipe);
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  int passes = 3, repeat = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--passes" && i + 1 < argc) passes = std::atoi(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc) repeat = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--passes N] [--repeat N]\n", argv[0]);
      return 2;
    }
  }
  if (passes < 1 || repeat < 1) {
    std::fprintf(stderr, "--passes and --repeat must be >= 1\n");
    return 2;
  }
  setenv("GST_PLUGIN_PATH", DTT_PLUGIN_DIR, 1);
  const std::string scratch = std::string(DTT_BENCH_SCRATCH);
  g_mkdir_with_parents(scratch.c_str(), 0755);
  setenv("GST_REGISTRY", (scratch + "/registry.bin").c_str(), 1);
  gst_init(&argc, &argv);
  const char* env = std::getenv("DTT_DATA");
  const std::string data = std::string(env && *env ? env : DTT_DATA_DEFAULT) + "/sbm/case5";

  std::vector<cv::Mat> frames;
  for (int i = 0; i < 31; ++i) {
    const std::string p = data + "/test/segseg_i" + std::to_string(i) + ".png";
    cv::Mat f = cv::imread(p, cv::IMREAD_COLOR);
    if (f.empty()) {
      std::fprintf(stderr, "cannot read %s (set DTT_DATA)\n", p.c_str());
      return 1;
    }
    frames.push_back(f);
  }
  const cv::Mat train = cv::imread(data + "/train.png", cv::IMREAD_COLOR);
  if (train.empty()) {
    std::fprintf(stderr, "cannot read %s/train.png (set DTT_DATA)\n", data.c_str());
    return 1;
  }
  dtt::Model model;
  const int id = model.addObject("pin", data + "/train.png");
  dtt::TrainOptions opt;
  opt.rotations = {0, 355, 5};
  opt.scales = {0.9f, 1.1f, 0.1f};
  dtt::trainFromImage(model, id, train, dtt::autoMask(train), opt);
  const std::string model_path = scratch + "/pin.dtt";
  dtt::saveModel(model, model_path);
  const int n = passes * static_cast<int>(frames.size());
  std::printf("pipeline bench: %zu VGA frames x %d passes, model with %zu templates, best of %d runs\n",
              frames.size(), passes, model.templates.size(), repeat);

  // 1. Engine directly.
  dtt::MatchOptions mo;  // the element defaults: threshold 80, one thread
  size_t detections = 0;
  // Like the pipeline, which loads the model and builds its matcher when it starts, the engine
  // run loads the file and builds its Matcher inside the timed region.
  auto engineRun = [&]() {
    detections = 0;
    Timing t;
    const double t0 = now(), c0 = cpuNow();
    const dtt::Matcher matcher(std::make_shared<const dtt::Model>(dtt::loadModel(model_path)));
    dtt::PyramidBuilder builder(matcher.model().params);  // what the elements use too
    for (int p = 0; p < passes; ++p)
      for (const cv::Mat& f : frames) {
        auto pyr = builder.build(f);
        detections += dtt::nms(matcher.match(*pyr, mo), dtt::NmsOptions()).size();  // dttnms's defaults
      }
    t.wall = now() - t0;
    t.cpu = cpuNow() - c0;
    return t;
  };
  const std::string caps = "video/x-raw,format=BGR,width=640,height=480,framerate=30/1";
  auto chain = [&](bool queue, int threads) {
    return std::string("dttgradient ! ") + (queue ? "queue max-size-buffers=4 ! " : "") + "dttmatch model=" +
           model_path + " threads=" + std::to_string(threads) + " ! dttnms";
  };
  auto check = [](const std::string& err) {
    if (!err.empty()) {
      std::fprintf(stderr, "pipeline failed: %s\n", err.c_str());
      std::exit(1);
    }
  };
  auto appsrcRun = [&](bool queue, int threads) {
    Timing t;
    check(runPipeline("appsrc name=src format=time block=true max-bytes=20000000 caps=" + caps + " ! " +
                          chain(queue, threads) + " ! fakesink sync=false",
                      &frames, passes, &t));
    return t;
  };
  const std::string clip = scratch + "/vga.avi";
  Timing enc;
  check(runPipeline("appsrc name=src format=time block=true caps=" + caps +
                        " ! videoconvert ! jpegenc quality=90 ! avimux ! filesink location=" + clip,
                    &frames, passes, &enc));
  const std::string decode = "filesrc location=" + clip + " ! decodebin ! videoconvert ! video/x-raw,format=BGR ! ";
  auto fileRun = [&](const std::string& middle) {
    Timing t;
    check(runPipeline(decode + middle + "fakesink sync=false", nullptr, 0, &t));
    return t;
  };
  // Interleaved repeats, so that load from elsewhere hits every variant alike. The overhead is
  // the median over the repeats of each repeat's own pipeline-versus-engine ratio.
  Timing engine, plain, queued, threaded, decode_only, file_dtt;
  std::vector<double> cpu_overhead, wall_overhead;
  for (int r = 0; r < repeat; ++r) {
    const Timing e = engineRun(), p = appsrcRun(false, 1);
    cpu_overhead.push_back(100 * (p.cpu - e.cpu) / e.cpu);
    wall_overhead.push_back(100 * (p.wall - e.wall) / e.wall);
    engine.keepBest(e);
    plain.keepBest(p);
    queued.keepBest(appsrcRun(true, 1));
    threaded.keepBest(appsrcRun(false, 2));
    decode_only.keepBest(fileRun(""));
    file_dtt.keepBest(fileRun(chain(false, 1) + " ! "));
  }
  auto row = [&](const char* what, const Timing& t) {
    std::printf("%-36s %7.2f ms/frame wall (%5.1f fps)  %7.2f ms/frame CPU\n", what, 1000 * t.wall / n, n / t.wall,
                1000 * t.cpu / n);
  };
  row("engine direct (1 thread)", engine);
  std::printf("  (%zu detections over the run)\n", detections);
  row("appsrc ! dtt ! fakesink (1 thread)", plain);
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t k = v.size();
    return k % 2 ? v[k / 2] : 0.5 * (v[k / 2 - 1] + v[k / 2]);
  };
  std::printf("  plugin overhead over the engine: %+.1f%% CPU, %+.1f%% wall (best runs); median of the %d "
              "interleaved runs' ratios %+.1f%% CPU, %+.1f%% wall\n",
              100 * (plain.cpu - engine.cpu) / engine.cpu, 100 * (plain.wall - engine.wall) / engine.wall, repeat,
              median(cpu_overhead), median(wall_overhead));
  row("  with queue gradient | match", queued);
  std::printf("  queue speed-up (wall): %.2fx\n", plain.wall / queued.wall);
  row("  no queue, dttmatch threads=2", threaded);
  row("filesrc MJPEG decode only", decode_only);
  row("filesrc ! decode ! dtt ! fakesink", file_dtt);
  return 0;
}
