// dtt-soak: a soak test of a live pipeline. Real frames (sbm/case5) are pushed live through
//   appsrc (live) ! videoconvert ! dttgradient ! tee
//     t. ! queue ! dttmatch ! dttnms ! dttoverlay ! dttjson ! fakesink sync=true
//     t. ! queue ! dttdetect ! fakesink sync=true
// while a separate thread swaps models (good ones, and now and then a truncated, corrupt, empty
// or missing file) and changes every property that may change while PLAYING, to random valid
// and now and then invalid values. Process resources are sampled every second; the growth rule
// is in resources.hpp and README.md. Exit 0 pass, 1 fail, 2 usage error. See --help.
#include "resources.hpp"

#include "dtt/learn/calibration.hpp"
#include "dtt/learn/dtt_opt.hpp"
#include "dtt/learn/negatives.hpp"
#include "dtt/model.hpp"
#include "dtt/train.hpp"

#include <fcntl.h>
#include <glib-unix.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr const char* kTool = "dtt-soak";
constexpr double kStallSeconds = 10;  // no frame at the sink for this long fails the run
constexpr double kPeakHoldSeconds = 2;
constexpr int kWidth = 640, kHeight = 480;

const char* const kUsage =
    "usage: dtt-soak [--minutes M] [--log-interval S] [--seed N] [--rate R] [--swap-every S]\n"
    "                [--fps F] [--source frames|pattern:NAME] [--json FILE] [--scratch DIR]\n"
    "                [--csv FILE] [--trace] [--no-trim] [--inject-leak]\n"
    "\n"
    "Soak test of a live dtt pipeline:\n"
    "  appsrc is-live=true (the real 640x480 frames of $DTT_DATA/sbm/case5/test, looped at F fps)\n"
    "  ! videoconvert ! dttgradient ! tee\n"
    "    t. ! queue leaky ! dttmatch ! dttnms ! dttoverlay ! dttjson post-messages=true ! fakesink sync=true\n"
    "    t. ! queue leaky ! dttdetect ! fakesink sync=true\n"
    "Three small models are trained at start-up into a scratch folder (the pin of sbm/case5, coarse;\n"
    "the pin finer, with DTT-OPT cascades and calibrated scores when opencv-doc's photos are there;\n"
    "pin and the part of sbm/case1). Every --swap-every seconds dttmatch's and dttdetect's `model` is\n"
    "set, while PLAYING, to the next model, every fourth time to a truncated, corrupt, empty or missing\n"
    "file (the element must keep its model and warn). A separate thread sets R properties a second on\n"
    "dttmatch, dttnms, dttoverlay, dttgradient, dttjson and dttdetect (all that may change while\n"
    "PLAYING): first every property to its heaviest value (held 2 s), then every listed value once, then\n"
    "random values from a seeded RNG, 10 % of them invalid (out of the GParamSpec's range: GLib must\n"
    "refuse them with a warning; or names the element must refuse). A refused value must leave the\n"
    "property as it was.\n"
    "\n"
    "Resources (VmRSS and Threads of /proc/self/status, open fds of /proc/self/fd) and frames are\n"
    "sampled every second (RSS right after malloc_trim, so it counts memory in use, not what the\n"
    "allocator keeps) and printed every S seconds. The rule: the warm-up lasts max(10 s, 20 % of the\n"
    "run) and at least until every value and every model has been set once; its samples are the\n"
    "baseline. After it, open fds and threads must never exceed the warm-up maximum, and the median RSS\n"
    "of the last third of all samples must not exceed the warm-up maximum by more than\n"
    "max(16 MiB, 10 %) (frames in flight, allocator slack). The run also fails on a pipeline ERROR, a\n"
    "GLib critical, a\n"
    "stall (no frame for 10 s), no frame or no detection at all, a refused value that changed a\n"
    "property, or a model swap that did not do what dttmatch documents.\n"
    "\n"
    "options:\n"
    "  --minutes M        run time after the pipeline is PLAYING, fractional (default 30)\n"
    "  --log-interval S   seconds between printed samples (default 60; the CI run uses 10)\n"
    "  --seed N           seed of the property and value choices (default 1)\n"
    "  --rate R           property changes per second, 0..200 (default 20)\n"
    "  --swap-every S     seconds between model swaps, 0 = none (default 2)\n"
    "  --fps F            frames per second of the live source, 1..60 (default 15)\n"
    "  --source SRC       frames (default) or pattern:NAME, a live videotestsrc pattern (e.g. pattern:ball;\n"
    "                     gives no detections, so the no-detection check is off)\n"
    "  --json FILE        where dttjson writes its lines (default /dev/null)\n"
    "  --scratch DIR      keep the trained models in DIR (default: a temporary folder, removed at exit)\n"
    "  --csv FILE         also write every one-second sample: t, rss, fds, threads, frames, detections\n"
    "                     and glibc's heap in use, free in its arenas and mmapped (MiB)\n"
    "  --trace            print every property change and model swap with its time (to find what a\n"
    "                     resource peak followed)\n"
    "  --no-trim          measure RSS as it is, without first returning the allocator's free memory to\n"
    "                     the system (malloc_trim); see README.md for why the default trims\n"
    "  --inject-leak      self-test of the check: leak 1 MiB a second, one fd and one thread per printed\n"
    "                     sample; the run must then fail, naming all three\n"
    "  --help             this text\n"
    "environment: DTT_DATA (default ../shared/data of the source tree), GST_PLUGIN_PATH (default the\n"
    "build's plugin folder), GST_REGISTRY (default a registry file in the build folder).\n"
    "exit status: 0 pass, 1 fail, 2 usage error.\n";

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// ---------------------------------------------------------------------------------------------
// Command line.

struct Options {
  double minutes = 30, log_interval = 60, rate = 20, swap_every = 2;
  int fps = 15;
  uint32_t seed = 1;
  std::string pattern;  // empty = real frames
  std::string json = "/dev/null";
  std::string scratch, csv;
  bool inject_leak = false, trace = false, trim = true;
};

bool parseDouble(const std::string& s, double lo, double hi, double& out) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end || errno || !std::isfinite(v) || v < lo || v > hi) return false;
  out = v;
  return true;
}

// 0 ok, 2 usage error (message printed), -1 --help printed.
int parseArgs(int argc, char** argv, Options& o) {
  auto bad = [](const std::string& msg) {
    std::fprintf(stderr, "%s: %s (see --help)\n", kTool, msg.c_str());
    return 2;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return -1;
    }
    if (a == "--inject-leak" || a == "--trace") {
      (a == "--trace" ? o.trace : o.inject_leak) = true;
      continue;
    }
    if (a == "--no-trim") {
      o.trim = false;
      continue;
    }
    static const std::set<std::string> with_value = {"--minutes", "--log-interval", "--seed", "--rate",
                                                      "--swap-every", "--fps", "--source", "--json", "--scratch",
                                                      "--csv"};
    if (!with_value.count(a)) return bad("unknown argument '" + a + "'");
    if (i + 1 >= argc) return bad(a + " needs a value");
    const std::string v = argv[++i];
    double d = 0;
    if (a == "--minutes") {
      if (!parseDouble(v, 1e-3, 7 * 24 * 60, d)) return bad("--minutes must be a number > 0 (at most a week)");
      o.minutes = d;
    } else if (a == "--log-interval") {
      if (!parseDouble(v, 1, 86400, d)) return bad("--log-interval must be 1..86400 seconds");
      o.log_interval = d;
    } else if (a == "--seed") {
      if (!parseDouble(v, 0, 4294967295.0, d) || d != std::floor(d)) return bad("--seed must be an integer 0..2^32-1");
      o.seed = static_cast<uint32_t>(d);
    } else if (a == "--rate") {
      if (!parseDouble(v, 0, 200, d)) return bad("--rate must be 0..200 changes a second");
      o.rate = d;
    } else if (a == "--swap-every") {
      if (!parseDouble(v, 0, 3600, d) || (d > 0 && d < 0.5)) return bad("--swap-every must be 0 (off) or 0.5..3600 s");
      o.swap_every = d;
    } else if (a == "--fps") {
      if (!parseDouble(v, 1, 60, d) || d != std::floor(d)) return bad("--fps must be an integer 1..60");
      o.fps = static_cast<int>(d);
    } else if (a == "--source") {
      if (v == "frames") o.pattern.clear();
      else if (v.rfind("pattern:", 0) == 0 && v.size() > 8) o.pattern = v.substr(8);
      else return bad("--source must be frames or pattern:NAME");
    } else if (a == "--json") {
      if (v.empty()) return bad("--json needs a file name");
      o.json = v;
    } else if (a == "--csv") {
      if (v.empty()) return bad("--csv needs a file name");
      o.csv = v;
    } else if (a == "--scratch") {
      if (v.empty()) return bad("--scratch needs a folder");
      o.scratch = v;
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// GLib log: GLib's refusals of invalid values are expected (counted, the first few shown);
// criticals are bugs and fail the run.

std::atomic<uint64_t> g_glib_warnings{0}, g_criticals{0};
std::mutex g_log_mutex;
std::string g_first_critical;

GLogWriterOutput logWriter(GLogLevelFlags level, const GLogField* fields, gsize n, gpointer data) {
  const char *domain = "", *message = "";
  for (gsize i = 0; i < n; ++i) {
    if (!std::strcmp(fields[i].key, "GLIB_DOMAIN") && fields[i].value) domain = static_cast<const char*>(fields[i].value);
    if (!std::strcmp(fields[i].key, "MESSAGE") && fields[i].value) message = static_cast<const char*>(fields[i].value);
  }
  if (level & (G_LOG_LEVEL_CRITICAL | G_LOG_LEVEL_ERROR)) {
    if (g_criticals++ == 0) {
      std::lock_guard<std::mutex> lock(g_log_mutex);
      g_first_critical = std::string(domain) + ": " + message;
    }
  } else if ((level & G_LOG_LEVEL_WARNING) && !std::strcmp(domain, "GLib-GObject") &&
             std::strstr(message, "invalid or out of range")) {
    const uint64_t k = ++g_glib_warnings;
    if (k > 3) return G_LOG_WRITER_HANDLED;
    if (k == 3) std::fprintf(stderr, "%s: (GLib refuses the invalid values, as it should; further ones are counted)\n", kTool);
  }
  return g_log_writer_default(level, fields, n, data);
}

// ---------------------------------------------------------------------------------------------
// Models.

struct ModelFile {
  std::string path, label;
  std::set<std::string> objects;  // empty for the bad files
  bool good = false;
};

// The part's picture (BGR) and mask: the PNG's alpha where it says something, else the auto mask.
cv::Mat readPart(const std::string& path, cv::Mat& mask) {
  cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw std::runtime_error("cannot read " + path + " (set DTT_DATA)");
  cv::Mat bgr;
  if (img.channels() == 4) {
    cv::cvtColor(img, bgr, cv::COLOR_BGRA2BGR);
    cv::Mat alpha;
    cv::extractChannel(img, alpha, 3);
    double lo = 0, hi = 0;
    cv::minMaxLoc(alpha, &lo, &hi);
    if (lo != hi) {
      mask = alpha > 127;
      return bgr;
    }
  } else if (img.channels() == 1) {
    cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = img;
  }
  mask = dtt::autoMask(bgr);
  return bgr;
}

std::vector<char> fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const char* data, size_t n) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data, static_cast<std::streamsize>(n));
  if (!out) throw std::runtime_error("cannot write " + path);
}

// Three distinct good models, then four bad files (each fails to load in its own way).
std::vector<ModelFile> trainModels(const std::string& data, const std::string& dir) {
  const double t0 = now();
  cv::Mat pin_mask, part_mask;
  const cv::Mat pin = readPart(data + "/sbm/case5/train.png", pin_mask);
  cv::Mat part = cv::imread(data + "/sbm/case1/train.png", cv::IMREAD_COLOR);
  if (part.empty()) throw std::runtime_error("cannot read " + data + "/sbm/case1/train.png (set DTT_DATA)");
  // The machined part lies at about x 130..400, y 110..380 (data README).
  part_mask = cv::Mat::zeros(part.size(), CV_8U);
  part_mask(cv::Rect(130, 110, 270, 270) & cv::Rect(0, 0, part.cols, part.rows)).setTo(255);

  auto train = [](dtt::Model& m, const std::string& name, const cv::Mat& img, const cv::Mat& mask, dtt::Range rot,
                  dtt::Range scales, int features) {
    dtt::TrainOptions opt;
    opt.rotations = rot;
    opt.scales = scales;
    opt.features.num_features = features;
    const int id = m.addObject(name);
    if (dtt::trainFromImage(m, id, img, mask, opt).kept == 0) throw std::runtime_error("no template learnt for " + name);
  };
  std::vector<ModelFile> files;
  auto save = [&](const dtt::Model& m, const std::string& file, const std::string& label) {
    ModelFile f;
    f.path = dir + "/" + file;
    f.label = label + " (" + std::to_string(m.templates.size()) + " templates)";
    for (const dtt::ObjectInfo& o : m.objects) f.objects.insert(o.name);
    f.good = true;
    dtt::saveModel(m, f.path);
    files.push_back(f);
  };
  {
    dtt::Model a;
    train(a, "pin", pin, pin_mask, {0, 350, 10}, {1, 1, 1}, 63);
    save(a, "pin-coarse.dtt", "pin, 10 deg steps");
  }
  {
    dtt::Model b;
    train(b, "pin", pin, pin_mask, {0, 355, 5}, {0.9f, 1.1f, 0.1f}, 48);
    std::string label = "pin, 5 deg steps and 3 scales";
    // DTT-OPT on a small negative pool: the matcher's cascade and calibration paths get used too.
    try {
      dtt::learn::NegativeOptions no;
      no.windows = 2000;
      no.max_images = 8;
      const auto pool = dtt::learn::buildNegativePool({dtt::learn::defaultNegativeFolder()}, b.params, no);
      dtt::learn::DttOptOptions oo;
      oo.negatives = 2000;
      oo.cluster.clusters = 4;
      dtt::learn::setCascades(b, 0, dtt::learn::buildCascades(b, 0, {}, pool, oo));
      dtt::learn::CalibrationOptions co;
      co.windows = 2000;
      dtt::learn::calibrateScores(b, pool, co);
      label += ", cascades and calibrated scores";
    } catch (const std::exception& e) {
      std::printf("soak: note: no cascades for the fine pin model (%s)\n", e.what());
    }
    save(b, "pin-fine.dtt", label);
  }
  {
    dtt::Model c;
    train(c, "pin", pin, pin_mask, {0, 345, 15}, {1, 1, 1}, 63);
    train(c, "part", part, part_mask, {-30, 30, 10}, {1, 1, 1}, 63);
    save(c, "pin-part.dtt", "pin and part");
  }
  // The bad ones, each a different way to fail: a short read, a CRC mismatch, no bytes, no file.
  const std::vector<char> bytes = fileBytes(files[0].path);
  if (bytes.size() < 64) throw std::runtime_error("model file " + files[0].path + " is implausibly small");
  std::vector<char> flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x5a;
  writeBytes(dir + "/truncated.dtt", bytes.data(), bytes.size() / 2);
  writeBytes(dir + "/corrupt.dtt", flipped.data(), flipped.size());
  writeBytes(dir + "/empty.dtt", nullptr, 0);
  for (const char* f : {"truncated.dtt", "corrupt.dtt", "empty.dtt", "missing.dtt"}) {
    ModelFile b;
    b.path = dir + "/" + f;
    b.label = f;
    files.push_back(b);
  }
  std::printf("soak: trained %s, %s, %s in %.1f s; bad files: truncated, corrupt, empty, missing\n",
              files[0].label.c_str(), files[1].label.c_str(), files[2].label.c_str(), now() - t0);
  return files;
}

// ---------------------------------------------------------------------------------------------
// Properties to change while PLAYING.

struct Knob {
  std::string element, prop;
  std::vector<std::string> values;   // valid; values[0] is the heaviest (set first, held together)
  std::vector<std::string> refused;  // strings the element itself must refuse
  GObject* object = nullptr;
  GParamSpec* pspec = nullptr;
};

std::vector<Knob> knobTable() {
  // The matcher settings dttmatch and the dttdetect bin share (same property names).
  const std::vector<Knob> matcher = {
      {"", "threshold", {"60", "70", "75", "80", "85", "90", "100"}, {}},
      {"", "color-check", {"0.8", "0", "0.5"}, {}},
      {"", "interval", {"1", "2", "3", "5"}, {}},
      {"", "threads", {"4", "1", "2", "3"}, {}},
      {"", "method", {"exhaustive", "auto"}, {}},
      {"", "calibrated", {"false", "true"}, {}},
      {"", "refine", {"full", "none", "fast"}, {}},
      {"", "min-fit", {"0", "0.3", "0.5", "0.8"}, {}},
      {"", "contour", {"true", "false"}, {}},
      {"", "objects", {"", "pin", "part", "pin,part", " pin , "}, {"nosuch", "pin,nosuch"}},
  };
  std::vector<Knob> t;
  for (const char* el : {"match", "detect"})
    for (Knob k : matcher) {
      k.element = el;
      t.push_back(k);
    }
  t.push_back({"match", "max-detections", {"0", "1", "5", "20"}, {}});
  t.push_back({"detect", "max-detections", {"0", "1", "3", "10"}, {}});
  t.push_back({"detect", "iou-threshold", {"1", "0.1", "0.3", "0.4", "0.7"}, {}});
  t.push_back({"detect", "nms-mode", {"per-object", "across-objects", "largest-wins"}, {}});
  t.push_back({"detect", "nms-overlap", {"mask", "box", "rbox"}, {}});
  t.push_back({"nms", "iou-threshold", {"1", "0.1", "0.3", "0.4", "0.7"}, {}});
  t.push_back({"nms", "mode", {"per-object", "across-objects", "largest-wins"}, {}});
  t.push_back({"nms", "max-detections", {"0", "1", "3", "10"}, {}});
  t.push_back({"nms", "max-per-object", {"0", "1", "3"}, {}});
  t.push_back({"detect", "max-per-object", {"0", "1", "3"}, {}});
  t.push_back({"nms", "overlap", {"mask", "box", "rbox"}, {}});
  t.push_back({"overlay", "draw", {"box+rbox+contour+label+features+pose", "box", "rbox+label", "contour+rbox+label"}, {}});
  t.push_back({"overlay", "thickness", {"8", "1", "2", "4"}, {}});
  t.push_back({"overlay", "draw-labels", {"true", "false"}, {}});
  t.push_back({"overlay", "draw-features", {"true", "false"}, {}});
  t.push_back({"overlay", "draw-pose", {"true", "false"}, {}});
  // The models' own pyramid parameters come up most often, so the maps are mostly shared.
  t.push_back({"gradient", "weak-threshold", {"20", "10", "10", "5"}, {}});
  t.push_back({"gradient", "vote-min", {"3", "5", "5", "7"}, {}});
  t.push_back({"gradient", "blur", {"3", "5", "5", "0", "4"}, {}});
  t.push_back({"gradient", "spreading", {"4,8,8", "4,8", "4,8", "5,8", "6"}, {"banana", "0,8", "4,8,8,8,8", "4,,8"}});
  t.push_back({"gradient", "debug-view", {"true", "false", "false"}, {}});
  t.push_back({"gradient", "color-map", {"true", "false"}, {}});
  t.push_back({"json", "post-messages", {"true", "false"}, {}});
  return t;
}

// A value of the property's type from the table's text; false when the text does not fit it.
bool valueFromText(GParamSpec* ps, const std::string& text, GValue* v) {
  g_value_init(v, ps->value_type);
  if (ps->value_type == G_TYPE_STRING) {
    g_value_set_string(v, text.c_str());
    return true;
  }
  return gst_value_deserialize(v, text.c_str());
}

// A value GLib's range check refuses (out of range, not in the enum, an unknown flag), or the
// next string the element must refuse; false for booleans and strings without such a list.
bool invalidValue(const Knob& k, std::mt19937& rng, GValue* v) {
  GParamSpec* ps = k.pspec;
  auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  if (G_IS_PARAM_SPEC_FLOAT(ps)) {
    const GParamSpecFloat* f = G_PARAM_SPEC_FLOAT(ps);
    g_value_init(v, G_TYPE_FLOAT);
    g_value_set_float(v, pick(2) ? f->maximum + 1 : f->minimum - 1);
    return true;
  }
  if (G_IS_PARAM_SPEC_INT(ps)) {
    const GParamSpecInt* s = G_PARAM_SPEC_INT(ps);
    std::vector<gint> c;
    if (s->minimum > G_MININT) c.push_back(s->minimum - 1);
    if (s->maximum < G_MAXINT) c.push_back(s->maximum + 1);
    if (c.empty()) return false;
    g_value_init(v, G_TYPE_INT);
    g_value_set_int(v, c[pick(c.size())]);
    return true;
  }
  if (G_IS_PARAM_SPEC_UINT(ps)) {
    const GParamSpecUInt* s = G_PARAM_SPEC_UINT(ps);
    std::vector<guint> c;
    if (s->minimum > 0) c.push_back(s->minimum - 1);
    if (s->maximum < G_MAXUINT) c.push_back(s->maximum + 1);
    if (c.empty()) return false;
    g_value_init(v, G_TYPE_UINT);
    g_value_set_uint(v, c[pick(c.size())]);
    return true;
  }
  if (G_IS_PARAM_SPEC_ENUM(ps)) {
    g_value_init(v, ps->value_type);
    g_value_set_enum(v, G_PARAM_SPEC_ENUM(ps)->enum_class->maximum + 1 + static_cast<int>(pick(3)));
    return true;
  }
  if (G_IS_PARAM_SPEC_FLAGS(ps)) {
    const guint mask = G_PARAM_SPEC_FLAGS(ps)->flags_class->mask;
    for (int b = 31; b >= 0; --b)
      if (!(mask & (1u << b))) {
        g_value_init(v, ps->value_type);
        g_value_set_flags(v, 1u << b);
        return true;
      }
    return false;
  }
  if (ps->value_type == G_TYPE_STRING && !k.refused.empty()) {
    g_value_init(v, G_TYPE_STRING);
    g_value_set_string(v, k.refused[pick(k.refused.size())].c_str());
    return true;
  }
  return false;
}

bool canBeInvalid(const Knob& k) {
  std::mt19937 probe(0);
  GValue v = G_VALUE_INIT;
  const bool ok = invalidValue(k, probe, &v);
  if (ok) g_value_unset(&v);
  return ok;
}

// Enums and flags by nick ("box+label"), values outside them as numbers; the rest as GStreamer
// writes them.
std::string valueText(const GValue* v) {
  if (G_VALUE_HOLDS_ENUM(v)) {
    GEnumClass* c = G_ENUM_CLASS(g_type_class_ref(G_VALUE_TYPE(v)));
    const GEnumValue* e = g_enum_get_value(c, g_value_get_enum(v));
    const std::string out = e ? e->value_nick : "(not in the enum: " + std::to_string(g_value_get_enum(v)) + ")";
    g_type_class_unref(c);
    return out;
  }
  if (G_VALUE_HOLDS_FLAGS(v)) {
    GFlagsClass* c = G_FLAGS_CLASS(g_type_class_ref(G_VALUE_TYPE(v)));
    guint bits = g_value_get_flags(v);
    std::string out;
    for (guint i = 0; i < c->n_values; ++i)
      if (c->values[i].value && (bits & c->values[i].value) == c->values[i].value) {
        out += (out.empty() ? "" : "+") + std::string(c->values[i].value_nick);
        bits &= ~c->values[i].value;
      }
    if (bits) {
      char b[40];
      std::snprintf(b, sizeof b, "%s(unknown flags 0x%x)", out.empty() ? "" : "+", bits);
      out += b;
    }
    g_type_class_unref(c);
    return out.empty() ? "0" : out;
  }
  gchar* s = gst_value_serialize(v);
  std::string out = s ? s : "(null)";
  g_free(s);
  return out;
}

// ---------------------------------------------------------------------------------------------
// The run.

struct Soak {
  Options opt;
  double duration = 0;
  GMainLoop* loop = nullptr;
  GstElement* pipeline = nullptr;
  std::map<std::string, GstElement*> el;  // by name, each holding a reference
  std::vector<Knob> knobs;
  std::vector<ModelFile> models;
  std::vector<GstBuffer*> frames;  // the live source's pictures (appsrc), looped
  GstElement* main_sink = nullptr;  // the end of dttmatch's branch (el["sink"])

  double t0 = 0;  // steady clock when PLAYING was reached
  double elapsed() const { return now() - t0; }
  std::atomic<bool> stop{false};
  std::mutex stop_mutex;
  std::condition_variable stop_cv;
  std::thread feeder, changer;

  // Held by the changer around each change and by the sampler, so a sample never sees a model
  // file open for loading or another half-done change.
  std::mutex quiet;

  // Counters, written by the threads named.
  std::atomic<uint64_t> pushed{0};                              // feeder
  std::atomic<uint64_t> frames_main{0}, frames_detect{0}, dets{0};  // streaming threads
  std::atomic<double> last_frame{0};
  std::atomic<uint64_t> sets_valid{0}, sets_invalid{0}, sets_refused{0}, sets_skipped{0};  // changer
  std::atomic<uint64_t> swaps_taken{0}, swaps_bad{0}, swaps_unfit{0}, match_taken{0};
  std::atomic<double> covered_at{-1};  // when every value and model had been set once
  bool warnings_fatal = false;         // G_DEBUG=fatal-warnings: GLib's refusals would abort
  uint64_t bus_warnings = 0, messages = 0;  // main loop
  std::map<std::string, uint64_t> warnings_by_element;
  std::set<std::string> warning_texts;

  std::mutex events_mutex;
  std::vector<std::string> failures;  // events that fail the run, in order
  void fail(const std::string& why) {
    std::lock_guard<std::mutex> lock(events_mutex);
    if (std::find(failures.begin(), failures.end(), why) == failures.end()) failures.push_back(why);
  }

  // Sampling, on the main loop.
  std::vector<soak::Sample> samples;
  double warmup_min = 0, warmup_end = -1;
  double next_log = 0, last_log_t = 0;
  uint64_t last_log_frames = 0;
  bool shutting_down = false;
  guint tick_source = 0, eos_timeout = 0, bus_watch = 0, sigint = 0, sigterm = 0;

  FILE* csv = nullptr;  // --csv

  // --inject-leak.
  std::vector<void*> leaked_memory;
  std::vector<int> leaked_fds;
  std::vector<std::thread> leaked_threads;
};

void sleepUntil(Soak& s, double t) {
  std::unique_lock<std::mutex> lock(s.stop_mutex);
  s.stop_cv.wait_for(lock, std::chrono::duration<double>(std::max(0.0, t - now())), [&] { return s.stop.load(); });
}

// Live source: one frame every 1/fps seconds, timestamped by appsrc (do-timestamp) at push;
// the leaky appsrc drops frames when the pipeline falls behind, as a camera would.
void feed(Soak& s) {
  GstAppSrc* src = GST_APP_SRC(s.el.at("src"));
  double next = now();
  for (size_t i = 0; !s.stop; ++i) {
    GstBuffer* b = gst_buffer_copy(s.frames[i % s.frames.size()]);  // shares the pixels
    if (gst_app_src_push_buffer(src, b) == GST_FLOW_OK) ++s.pushed;
    next += 1.0 / s.opt.fps;
    if (next < now() - 1) next = now();  // after a long stop, don't burst
    sleepUntil(s, next);
  }
}

// Sets one knob; invalid = a value GLib or the element must refuse, which must leave the
// property unchanged.
void setKnob(Soak& s, const Knob& k, const std::string* text, std::mt19937& rng, bool warnings_fatal) {
  GValue v = G_VALUE_INIT;
  if (text) {
    valueFromText(k.pspec, *text, &v);  // checked at start-up
  } else if (!invalidValue(k, rng, &v)) {
    return;
  }
  GValue check = G_VALUE_INIT;
  g_value_init(&check, k.pspec->value_type);
  g_value_copy(&v, &check);
  const bool glib_refuses = g_param_value_validate(k.pspec, &check);
  g_value_unset(&check);
  if (glib_refuses && warnings_fatal) {  // G_DEBUG=fatal-warnings: GLib's warning would abort
    ++s.sets_skipped;
    g_value_unset(&v);
    return;
  }
  GValue before = G_VALUE_INIT, after = G_VALUE_INIT;
  g_value_init(&before, k.pspec->value_type);
  g_value_init(&after, k.pspec->value_type);
  g_object_get_property(k.object, k.prop.c_str(), &before);
  g_object_set_property(k.object, k.prop.c_str(), &v);
  g_object_get_property(k.object, k.prop.c_str(), &after);
  if (s.opt.trace)
    std::printf("soak: trace t=%.2f %s %s=%s%s\n", s.elapsed(), k.element.c_str(), k.prop.c_str(), valueText(&v).c_str(),
                text ? "" : " (invalid)");
  if (text) {
    ++s.sets_valid;
  } else {
    ++(glib_refuses ? s.sets_invalid : s.sets_refused);
    if (gst_value_compare(&before, &after) != GST_VALUE_EQUAL)
      s.fail(k.element + " " + k.prop + ": the refused value " + valueText(&v) + " changed it from " +
             valueText(&before) + " to " + valueText(&after));
  }
  g_value_unset(&v);
  g_value_unset(&before);
  g_value_unset(&after);
}

std::string getString(GObject* o, const char* prop) {
  gchar* v = nullptr;
  g_object_get(o, prop, &v, nullptr);
  std::string out = v ? v : "";
  g_free(v);
  return out;
}

// Sets `model` on dttmatch or dttdetect and checks the documented outcome: a good file whose
// objects cover the element's `objects` is swapped in; anything else keeps the old model.
void swapModel(Soak& s, const char* element, const ModelFile& f) {
  GObject* o = G_OBJECT(s.el.at(element));
  const std::string old = getString(o, "model");
  std::set<std::string> wanted;
  {
    std::stringstream in(getString(o, "objects"));
    std::string name;
    while (std::getline(in, name, ',')) {
      const auto b = name.find_first_not_of(' '), e = name.find_last_not_of(' ');
      if (b != std::string::npos) wanted.insert(name.substr(b, e - b + 1));
    }
  }
  const bool fits = f.good && std::includes(f.objects.begin(), f.objects.end(), wanted.begin(), wanted.end());
  g_object_set(o, "model", f.path.c_str(), nullptr);
  const std::string now_model = getString(o, "model");
  if (s.opt.trace) std::printf("soak: trace t=%.2f %s model=%s\n", s.elapsed(), element, f.label.c_str());
  const std::string expected = fits ? f.path : old;
  if (now_model != expected)
    s.fail(std::string(element) + ": setting model to " + f.label + " left model=" + now_model + ", expected " + expected);
  if (fits) {
    ++s.swaps_taken;
    if (!std::strcmp(element, "match")) ++s.match_taken;
  } else {
    ++(f.good ? s.swaps_unfit : s.swaps_bad);
  }
}

void change(Soak& s) {
  std::mt19937 rng(s.opt.seed);
  const bool warnings_fatal = s.warnings_fatal;

  // Phase 0: every knob at its heaviest value; phase 1: every value of every knob once, in a
  // seeded order; phase 2: random, 10 % invalid.
  std::vector<std::pair<size_t, std::string>> plan;
  for (size_t i = 0; i < s.knobs.size(); ++i) plan.emplace_back(i, s.knobs[i].values[0]);
  const size_t peak_end = plan.size();
  std::vector<std::pair<size_t, std::string>> pass;
  for (size_t i = 0; i < s.knobs.size(); ++i) {
    std::set<std::string> seen;
    for (const std::string& v : s.knobs[i].values)
      if (seen.insert(v).second) pass.emplace_back(i, v);
  }
  std::shuffle(pass.begin(), pass.end(), rng);
  plan.insert(plan.end(), pass.begin(), pass.end());
  std::vector<size_t> invalid_able;
  for (size_t i = 0; i < s.knobs.size(); ++i)
    if (canBeInvalid(s.knobs[i])) invalid_able.push_back(i);

  // Swaps: the good models round-robin, every fourth one a bad file (a different kind each
  // time); dttdetect runs one model ahead of dttmatch.
  std::vector<const ModelFile*> good, bad;
  for (const ModelFile& f : s.models) (f.good ? good : bad).push_back(&f);
  auto swapFile = [&](int element, int tick) -> const ModelFile& {
    if (tick % 4 == 2) return *bad[(tick / 4 + element) % bad.size()];
    const int goods = tick - (tick + 1) / 4;  // good swaps before this one
    return *good[(element + 1 + goods) % good.size()];
  };

  size_t step = 0;
  int swap_tick = 0;
  const double period = s.opt.rate > 0 ? 1.0 / s.opt.rate : 0;
  double next_set = s.elapsed(), next_swap = s.opt.swap_every, hold_until = -1;
  while (!s.stop) {
    double t = s.elapsed();
    if (s.opt.swap_every > 0 && t >= next_swap) {
      std::lock_guard<std::mutex> lock(s.quiet);
      swapModel(s, "match", swapFile(0, swap_tick));
      swapModel(s, "detect", swapFile(1, swap_tick));
      ++swap_tick;
      next_swap += s.opt.swap_every;
    }
    if (period > 0 && t >= next_set && t >= hold_until) {
      std::lock_guard<std::mutex> lock(s.quiet);
      if (step < plan.size()) {
        setKnob(s, s.knobs[plan[step].first], &plan[step].second, rng, warnings_fatal);
        if (++step == peak_end) hold_until = s.elapsed() + kPeakHoldSeconds;
      } else if (!invalid_able.empty() && rng() % 10 == 0) {
        setKnob(s, s.knobs[invalid_able[rng() % invalid_able.size()]], nullptr, rng, warnings_fatal);
      } else {
        const Knob& k = s.knobs[rng() % s.knobs.size()];
        setKnob(s, k, &k.values[rng() % k.values.size()], rng, warnings_fatal);
      }
      next_set += period;
      if (next_set < s.elapsed() - 1) next_set = s.elapsed();
    }
    t = s.elapsed();
    if (s.covered_at < 0 && (period == 0 || step >= plan.size()) && (s.opt.swap_every == 0 || swap_tick >= 4))
      s.covered_at = t;
    double wake = 1e30;
    if (period > 0) wake = std::min(wake, std::max(next_set, hold_until));
    if (s.opt.swap_every > 0) wake = std::min(wake, next_swap);
    sleepUntil(s, s.t0 + std::min(wake, t + 1.0));
  }
}

// The warm-up estimate before the run, for the usage check (the real end is when it happened).
double warmupEstimate(const Soak& s) {
  size_t values = 0;
  for (const Knob& k : s.knobs) values += std::set<std::string>(k.values.begin(), k.values.end()).size();
  const double props = s.opt.rate > 0 ? (s.knobs.size() + values) / s.opt.rate + kPeakHoldSeconds : 0;
  return std::max({10.0, 0.2 * s.duration, props, 4 * s.opt.swap_every}) + 1;
}

void stopThreads(Soak& s) {
  {
    std::lock_guard<std::mutex> lock(s.stop_mutex);
    s.stop = true;
  }
  s.stop_cv.notify_all();
  if (s.feeder.joinable()) s.feeder.join();
  if (s.changer.joinable()) s.changer.join();
}

gboolean onEosTimeout(gpointer data) {
  Soak& s = *static_cast<Soak*>(data);
  s.eos_timeout = 0;
  s.fail("no EOS within 10 s of the end of the stream");
  g_main_loop_quit(s.loop);
  return G_SOURCE_REMOVE;
}

// graceful: EOS through the pipeline (the normal end); otherwise stop at once (error, stall).
void shutdown(Soak& s, bool graceful) {
  if (s.shutting_down) return;
  s.shutting_down = true;
  stopThreads(s);
  if (!graceful) {
    g_main_loop_quit(s.loop);
    return;
  }
  if (s.opt.pattern.empty()) gst_app_src_end_of_stream(GST_APP_SRC(s.el.at("src")));
  else gst_element_send_event(s.pipeline, gst_event_new_eos());
  s.eos_timeout = g_timeout_add_seconds(10, onEosTimeout, &s);
}

// The allocator's view (glibc), MiB: in use, free but kept in its arenas, mmapped blocks; -1 where
// unknown. A leak grows `used`; allocator slack grows `free`.
struct Heap {
  double used = -1, free = -1, mapped = -1;
};

Heap heapNow() {
  Heap h;
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const struct mallinfo2 mi = mallinfo2();
  h.used = (mi.uordblks + mi.hblkhd) / 1048576.0;
  h.free = mi.fordblks / 1048576.0;
  h.mapped = mi.hblkhd / 1048576.0;
#endif
  return h;
}

void printSample(Soak& s, const soak::Sample& x) {
  const double dt = x.t - s.last_log_t;
  const double fps = dt > 0.5 ? (x.frames - s.last_log_frames) / dt : 0;
  const Heap heap = heapNow();
  char heap_text[32] = "";
  if (heap.used >= 0) std::snprintf(heap_text, sizeof heap_text, " (heap %.0f)", heap.used);
  std::printf("soak: t=%7.1f s  rss %6.1f MiB%s  fds %3d  threads %3d  frames %8llu (%4.1f fps)  detections %llu  "
              "sets %llu+%llu invalid  swaps %llu/%llu  warnings %llu\n",
              x.t, x.rss_mib, heap_text, x.fds, x.threads, static_cast<unsigned long long>(x.frames), fps,
              static_cast<unsigned long long>(s.dets.load()), static_cast<unsigned long long>(s.sets_valid.load()),
              static_cast<unsigned long long>(s.sets_invalid + s.sets_refused),
              static_cast<unsigned long long>(s.swaps_taken.load()),
              static_cast<unsigned long long>(s.swaps_taken + s.swaps_bad + s.swaps_unfit),
              static_cast<unsigned long long>(s.bus_warnings));
  s.last_log_t = x.t;
  s.last_log_frames = x.frames;
}

void injectLeaks(Soak& s, bool log_tick) {
  constexpr size_t kMiB = 1 << 20;
  void* p = std::malloc(kMiB);
  if (p) std::memset(p, 0xa5, kMiB);  // touched, so it is resident
  s.leaked_memory.push_back(p);
  if (!log_tick) return;
  s.leaked_fds.push_back(open("/dev/null", O_RDONLY | O_CLOEXEC));
  s.leaked_threads.emplace_back([&s] {  // sleeps until the end
    std::unique_lock<std::mutex> lock(s.stop_mutex);
    s.stop_cv.wait(lock, [&] { return s.stop.load(); });
  });
}

// Every second: sample, print every log interval, watch for a stall, end the run on time.
gboolean onTick(gpointer data) {
  Soak& s = *static_cast<Soak*>(data);
  if (s.shutting_down) return G_SOURCE_CONTINUE;
  const double t = s.elapsed();
  const bool log_tick = t + 0.05 >= s.next_log || t >= s.duration;
  if (s.opt.inject_leak) injectLeaks(s, log_tick);
  soak::Sample x;
  std::string err;
  {
    std::lock_guard<std::mutex> lock(s.quiet);
#ifdef __GLIBC__
    // RSS as memory in use: glibc keeps freed memory resident (and one live chunk can pin the
    // free space below it), so a burst of allocations would otherwise show for the rest of the
    // run. Leaked memory is in use and stays.
    if (s.opt.trim) malloc_trim(0);
#endif
    if (!soak::readProcess(x, err)) {
      s.fail(err);
      shutdown(s, false);
      return G_SOURCE_CONTINUE;
    }
  }
  x.t = t;
  x.frames = s.frames_main;
  s.samples.push_back(x);
  const Heap heap = heapNow();
  if (s.csv)
    std::fprintf(s.csv, "%.2f,%.1f,%d,%d,%llu,%llu,%.1f,%.1f,%.1f\n", x.t, x.rss_mib, x.fds, x.threads,
                 static_cast<unsigned long long>(x.frames), static_cast<unsigned long long>(s.dets.load()), heap.used,
                 heap.free, heap.mapped);
  if (log_tick) {
    printSample(s, x);
    while (s.next_log <= t + 0.05) s.next_log += s.opt.log_interval;
  }
  if (s.warmup_end < 0 && t >= s.warmup_min && s.covered_at >= 0) {
    s.warmup_end = t;
    std::printf("soak: warm-up over at t=%.1f s (every value set and every model swapped in at t=%.1f s)\n", t,
                s.covered_at.load());
  }
  if (s.warmup_end < 0 && t > 0.5 * s.duration) {
    s.fail("the warm-up did not finish by half the run (raise --rate or --minutes)");
    shutdown(s, false);
    return G_SOURCE_CONTINUE;
  }
  if (now() - s.last_frame > kStallSeconds) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "stalled: no frame reached the sink for %.0f s (at t=%.1f s, after %llu frames)",
                  now() - s.last_frame, t, static_cast<unsigned long long>(s.frames_main.load()));
    s.fail(buf);
    shutdown(s, false);
    return G_SOURCE_CONTINUE;
  }
  if (t >= s.duration) shutdown(s, true);
  return G_SOURCE_CONTINUE;
}

// "soak-detect.match" for the dttmatch inside the dttdetect bin, "soak-match" for the other.
std::string shortName(GstObject* o, GstElement* top) {
  std::string name = GST_OBJECT_NAME(o);
  for (GstObject* p = GST_OBJECT_PARENT(o); p && p != GST_OBJECT(top); p = GST_OBJECT_PARENT(p))
    name = std::string(GST_OBJECT_NAME(p)) + "." + name;
  return name;
}

gboolean onBus(GstBus*, GstMessage* msg, gpointer data) {
  Soak& s = *static_cast<Soak*>(data);
  switch (GST_MESSAGE_TYPE(msg)) {
    case GST_MESSAGE_ERROR: {
      GError* e = nullptr;
      gchar* dbg = nullptr;
      gst_message_parse_error(msg, &e, &dbg);
      s.fail(std::string("pipeline error from ") + GST_OBJECT_NAME(GST_MESSAGE_SRC(msg)) + ": " + e->message +
             (dbg ? std::string(" (") + dbg + ")" : std::string()));
      g_error_free(e);
      g_free(dbg);
      shutdown(s, false);
      break;
    }
    case GST_MESSAGE_WARNING: {
      GError* e = nullptr;
      gst_message_parse_warning(msg, &e, nullptr);
      const std::string from = shortName(GST_MESSAGE_SRC(msg), s.pipeline);
      ++s.bus_warnings;
      ++s.warnings_by_element[from];
      // Show each kind once (the model paths make the texts of the bad swaps distinct enough).
      if (s.warning_texts.size() < 16 && s.warning_texts.insert(from + ": " + e->message).second)
        std::printf("soak: warning from %s: %s\n", from.c_str(), e->message);
      g_error_free(e);
      break;
    }
    case GST_MESSAGE_ELEMENT:
      if (gst_message_has_name(msg, "dtt-detections")) ++s.messages;
      break;
    case GST_MESSAGE_EOS:
      g_main_loop_quit(s.loop);
      break;
    default:
      break;
  }
  return G_SOURCE_CONTINUE;
}

gboolean onSignal(gpointer data) {
  Soak& s = *static_cast<Soak*>(data);
  s.fail("interrupted");
  shutdown(s, true);
  return G_SOURCE_CONTINUE;
}

GstPadProbeReturn countFrames(GstPad* pad, GstPadProbeInfo* info, gpointer data) {
  Soak& s = *static_cast<Soak*>(data);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  if (GST_PAD_PARENT(pad) == s.main_sink) {
    ++s.frames_main;
    s.dets += gst_buffer_get_n_meta(buf, GST_VIDEO_REGION_OF_INTEREST_META_API_TYPE);
    s.last_frame = now();
  } else {
    ++s.frames_detect;
  }
  return GST_PAD_PROBE_OK;
}

// Looks up every knob's property and checks the table against the elements: each value fits,
// each property may change while PLAYING; notes the dtt properties the table leaves out.
bool resolveKnobs(Soak& s) {
  std::set<std::string> covered;
  for (Knob& k : s.knobs) {
    k.object = G_OBJECT(s.el.at(k.element));
    k.pspec = g_object_class_find_property(G_OBJECT_GET_CLASS(k.object), k.prop.c_str());
    if (!k.pspec || !(k.pspec->flags & G_PARAM_WRITABLE) || !(k.pspec->flags & GST_PARAM_MUTABLE_PLAYING)) {
      std::fprintf(stderr, "%s: %s has no property %s that may change while PLAYING\n", kTool, k.element.c_str(),
                   k.prop.c_str());
      return false;
    }
    for (const std::string& text : k.values) {
      GValue v = G_VALUE_INIT;
      const bool ok = valueFromText(k.pspec, text, &v) && !g_param_value_validate(k.pspec, &v);
      g_value_unset(&v);
      if (!ok) {
        std::fprintf(stderr, "%s: value \"%s\" does not fit %s %s\n", kTool, text.c_str(), k.element.c_str(),
                     k.prop.c_str());
        return false;
      }
    }
    covered.insert(k.element + " " + k.prop);
  }
  std::string left;
  for (const char* name : {"gradient", "match", "nms", "overlay", "json", "detect"}) {
    GstElement* e = s.el.at(name);
    guint n = 0;
    GParamSpec** specs = g_object_class_list_properties(G_OBJECT_GET_CLASS(e), &n);
    for (guint i = 0; i < n; ++i)
      if (specs[i]->owner_type == G_OBJECT_TYPE(e) && (specs[i]->flags & G_PARAM_WRITABLE) &&
          (specs[i]->flags & GST_PARAM_MUTABLE_PLAYING) && std::strcmp(specs[i]->name, "model") &&
          !covered.count(std::string(name) + " " + specs[i]->name))
        left += std::string(" ") + name + "." + specs[i]->name;
    g_free(specs);
  }
  if (!left.empty()) std::printf("soak: note: properties changeable while PLAYING but not exercised:%s\n", left.c_str());
  return true;
}

bool loadFrames(Soak& s, const std::string& data) {
  for (int i = 0;; ++i) {
    const std::string p = data + "/sbm/case5/test/segseg_i" + std::to_string(i) + ".png";
    if (!std::filesystem::exists(p)) break;
    const cv::Mat f = cv::imread(p, cv::IMREAD_COLOR);
    if (f.cols != kWidth || f.rows != kHeight || !f.isContinuous()) {
      std::fprintf(stderr, "%s: %s is not a readable %dx%d picture\n", kTool, p.c_str(), kWidth, kHeight);
      return false;
    }
    const size_t n = f.total() * f.elemSize();
    GstBuffer* b = gst_buffer_new_allocate(nullptr, n, nullptr);
    gst_buffer_fill(b, 0, f.data, n);
    s.frames.push_back(b);
  }
  if (s.frames.empty()) {
    std::fprintf(stderr, "%s: no frames at %s/sbm/case5/test/segseg_i0.png (set DTT_DATA)\n", kTool, data.c_str());
    return false;
  }
  return true;
}

bool buildPipeline(Soak& s) {
  const std::string caps = "video/x-raw,format=BGR,width=" + std::to_string(kWidth) + ",height=" +
                           std::to_string(kHeight) + ",framerate=" + std::to_string(s.opt.fps) + "/1";
  const std::string src = s.opt.pattern.empty()
                              ? "appsrc name=soak-src is-live=true format=time do-timestamp=true block=false "
                                "max-buffers=2 leaky-type=downstream"
                              : "videotestsrc name=soak-src is-live=true pattern=" + s.opt.pattern;
  const std::string queue = "queue max-size-buffers=3 max-size-bytes=0 max-size-time=0 leaky=downstream";
  // The names are unique in the whole pipeline: dttdetect's children are called gradient, match and nms.
  const std::string desc = src + " ! " + caps + " ! videoconvert ! video/x-raw,format=BGR ! "
                           "dttgradient name=soak-gradient ! tee name=t t. ! " + queue + " ! dttmatch name=soak-match ! "
                           "dttnms name=soak-nms ! dttoverlay name=soak-overlay ! dttjson name=soak-json ! "
                           "fakesink name=soak-sink sync=true t. ! " + queue + " ! dttdetect name=soak-detect ! "
                           "fakesink name=soak-sink2 sync=true";
  GError* err = nullptr;
  s.pipeline = gst_parse_launch_full(desc.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (!s.pipeline) {
    std::fprintf(stderr, "%s: cannot build the pipeline: %s\n  (is GST_PLUGIN_PATH=%s right?)\n", kTool,
                 err ? err->message : "?", g_getenv("GST_PLUGIN_PATH"));
    if (err) g_error_free(err);
    return false;
  }
  for (const char* name : {"src", "gradient", "match", "nms", "overlay", "json", "sink", "detect", "sink2"})
    s.el[name] = gst_bin_get_by_name(GST_BIN(s.pipeline), (std::string("soak-") + name).c_str());
  s.main_sink = s.el["sink"];
  if (s.opt.pattern.empty()) {
    GstCaps* c = gst_caps_from_string(caps.c_str());
    g_object_set(s.el["src"], "caps", c, nullptr);
    gst_caps_unref(c);
  }
  const char* first = s.models[0].path.c_str();
  g_object_set(s.el["gradient"], "color-map", TRUE, nullptr);
  g_object_set(s.el["match"], "model", first, "threads", 2, nullptr);
  g_object_set(s.el["overlay"], "model", first, nullptr);
  g_object_set(s.el["json"], "location", s.opt.json.c_str(), "post-messages", TRUE, nullptr);
  g_object_set(s.el["detect"], "model", s.models[1].path.c_str(), "interval", 2, nullptr);
  for (const char* sink : {"sink", "sink2"}) {
    GstPad* pad = gst_element_get_static_pad(s.el[sink], "sink");
    gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, countFrames, &s, nullptr);
    gst_object_unref(pad);
  }
  std::printf("soak: pipeline: %s\n", desc.c_str());
  return true;
}

// Frees what the run holds, in the order that lets nothing of ours outlive gst_deinit.
void cleanUp(Soak& s) {
  stopThreads(s);
  for (std::thread& t : s.leaked_threads) t.join();
  for (int fd : s.leaked_fds)
    if (fd >= 0) close(fd);
  for (void* p : s.leaked_memory) std::free(p);
  for (guint* id : {&s.tick_source, &s.eos_timeout, &s.bus_watch, &s.sigint, &s.sigterm})
    if (*id) {
      g_source_remove(*id);
      *id = 0;
    }
  if (s.pipeline) gst_element_set_state(s.pipeline, GST_STATE_NULL);
  for (auto& e : s.el)
    if (e.second) gst_object_unref(e.second);
  s.el.clear();
  if (s.pipeline) gst_object_unref(s.pipeline);
  s.pipeline = nullptr;
  for (GstBuffer* b : s.frames) gst_buffer_unref(b);
  s.frames.clear();
  if (s.csv) std::fclose(s.csv);
  s.csv = nullptr;
  if (s.loop) g_main_loop_unref(s.loop);
  s.loop = nullptr;
}

int run(Soak& s) {
  s.knobs = knobTable();
  s.duration = s.opt.minutes * 60;
  s.warmup_min = std::max(10.0, 0.2 * s.duration);
  if (warmupEstimate(s) > 0.5 * s.duration) {
    std::fprintf(stderr, "%s: --minutes %g is too short: the warm-up takes about %.0f s and must end by half the run\n",
                 kTool, s.opt.minutes, warmupEstimate(s));
    return 2;
  }
  const char* env = std::getenv("DTT_DATA");
  const std::string data = env && *env ? env : DTT_DATA_DEFAULT;
  if (s.opt.pattern.empty() && !loadFrames(s, data)) return 1;
  if (!s.opt.pattern.empty()) {
    GstElement* probe = gst_element_factory_make("videotestsrc", nullptr);
    GParamSpec* ps = probe ? g_object_class_find_property(G_OBJECT_GET_CLASS(probe), "pattern") : nullptr;
    const bool ok = ps && g_enum_get_value_by_nick(G_PARAM_SPEC_ENUM(ps)->enum_class, s.opt.pattern.c_str());
    if (probe) gst_object_unref(probe);
    if (!ok) {
      std::fprintf(stderr, "%s: videotestsrc has no pattern \"%s\" (see gst-inspect-1.0 videotestsrc)\n", kTool,
                   s.opt.pattern.c_str());
      return 2;
    }
  }
  try {
    s.models = trainModels(data, s.opt.scratch);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: training the models failed: %s\n", kTool, e.what());
    return 1;
  }
#ifdef __GLIBC__
  malloc_trim(0);  // training's garbage back to the system before the baseline
#endif
  if (!buildPipeline(s)) return 1;
  if (!resolveKnobs(s)) return 1;
  std::printf("soak: %.1f min at %d fps, seed %u, %.0f property changes/s over %zu properties, model swaps every %g s; "
              "warm-up at least %.0f s; RSS margin max(16 MiB, 10 %%)%s\n",
              s.opt.minutes, s.opt.fps, s.opt.seed, s.opt.rate, s.knobs.size(), s.opt.swap_every, s.warmup_min,
              s.opt.inject_leak ? "; INJECTING LEAKS (self-test: must fail)" : "");

  if (!s.opt.csv.empty()) {
    s.csv = std::fopen(s.opt.csv.c_str(), "w");
    if (!s.csv) {
      std::fprintf(stderr, "%s: cannot write %s: %s\n", kTool, s.opt.csv.c_str(), std::strerror(errno));
      return 1;
    }
    std::fputs("t,rss_mib,fds,threads,frames,detections,heap_used_mib,heap_free_mib,mmapped_mib\n", s.csv);
  }
  s.loop = g_main_loop_new(nullptr, FALSE);
  GstBus* bus = gst_element_get_bus(s.pipeline);
  s.bus_watch = gst_bus_add_watch(bus, onBus, &s);
  gst_object_unref(bus);
  s.sigint = g_unix_signal_add(SIGINT, onSignal, &s);
  s.sigterm = g_unix_signal_add(SIGTERM, onSignal, &s);
  s.t0 = now();
  s.last_frame = now();
  if (s.opt.pattern.empty()) s.feeder = std::thread(feed, std::ref(s));  // a live source pushes from the start
  if (gst_element_set_state(s.pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE ||
      gst_element_get_state(s.pipeline, nullptr, nullptr, 30 * GST_SECOND) != GST_STATE_CHANGE_SUCCESS) {
    // The bus holds the reason.
    GstBus* b = gst_element_get_bus(s.pipeline);
    while (GstMessage* m = gst_bus_pop_filtered(b, GST_MESSAGE_ERROR)) {
      onBus(b, m, &s);
      gst_message_unref(m);
    }
    gst_object_unref(b);
    s.fail("the pipeline did not start (PLAYING not reached within 30 s)");
    return 1;
  }
  s.t0 = now();
  s.last_frame = now();
  s.changer = std::thread(change, std::ref(s));
  onTick(&s);  // the t=0 sample
  s.tick_source = g_timeout_add(1000, onTick, &s);
  g_main_loop_run(s.loop);
  stopThreads(s);
  GstElement* match = s.el.at("match");
  guint64 element_swaps = 0;
  g_object_get(match, "model-swaps", &element_swaps, nullptr);
  if (element_swaps != s.match_taken)
    s.fail("dttmatch counts " + std::to_string(element_swaps) + " model swaps, the soak saw " +
           std::to_string(s.match_taken.load()) + " taken");
  return -1;  // go on to the verdict
}

}  // namespace

int main(int argc, char** argv) {
  setvbuf(stdout, nullptr, _IOLBF, 0);  // one line at a time into a log file, too
  Soak s;
  const int rc = parseArgs(argc, argv, s.opt);
  if (rc) return rc < 0 ? 0 : rc;
  g_log_set_writer_func(logWriter, nullptr, nullptr);
  const GLogLevelFlags fatal = g_log_set_always_fatal(static_cast<GLogLevelFlags>(G_LOG_FATAL_MASK));
  g_log_set_always_fatal(fatal);
  s.warnings_fatal = fatal & G_LOG_LEVEL_WARNING;
  setenv("GST_PLUGIN_PATH", DTT_PLUGIN_DIR, 0);
  setenv("GST_REGISTRY", DTT_SOAK_REGISTRY, 0);
  gst_init(nullptr, nullptr);

  bool temp_scratch = false;
  if (s.opt.scratch.empty()) {
    gchar* d = g_dir_make_tmp("dtt-soak-XXXXXX", nullptr);
    if (!d) {
      std::fprintf(stderr, "%s: cannot make a temporary folder\n", kTool);
      return 1;
    }
    s.opt.scratch = d;
    g_free(d);
    temp_scratch = true;
  } else if (g_mkdir_with_parents(s.opt.scratch.c_str(), 0755) != 0) {
    std::fprintf(stderr, "%s: cannot make %s: %s\n", kTool, s.opt.scratch.c_str(), std::strerror(errno));
    return 1;
  }
  const double started = now();
  int status = run(s);
  const double ran = s.t0 > 0 ? now() - s.t0 : 0;
  cleanUp(s);
  if (temp_scratch) {
    std::error_code ec;
    std::filesystem::remove_all(s.opt.scratch, ec);
  }
  if (status >= 0) {
    for (const std::string& f : s.failures) std::printf("soak: FAIL: %s\n", f.c_str());
    gst_deinit();
    return status;
  }

  // The verdict.
  soak::Rule rule;
  rule.warmup_s = s.warmup_end >= 0 ? s.warmup_end : s.warmup_min;
  const soak::Verdict v = soak::checkGrowth(s.samples, rule);
  const std::string pushed = s.opt.pattern.empty() ? " (" + std::to_string(s.pushed.load()) + " pushed)" : "";
  std::printf("soak: ran %.1f s (%.1f s with start-up): %llu frames at the main sink%s, %llu at dttdetect's; %llu "
              "detections, %llu dtt-detections messages\n",
              ran, now() - started, static_cast<unsigned long long>(s.frames_main.load()), pushed.c_str(),
              static_cast<unsigned long long>(s.frames_detect.load()),
              static_cast<unsigned long long>(s.dets.load()), static_cast<unsigned long long>(s.messages));
  std::printf("soak: property sets: %llu valid, %llu invalid refused by GLib (%llu GLib warnings), %llu refused by "
              "the elements%s; model swaps: %llu taken, %llu bad files kept the old model, %llu good files kept it "
              "(objects did not fit)\n",
              static_cast<unsigned long long>(s.sets_valid.load()),
              static_cast<unsigned long long>(s.sets_invalid.load()),
              static_cast<unsigned long long>(g_glib_warnings.load()),
              static_cast<unsigned long long>(s.sets_refused.load()),
              s.sets_skipped ? (", " + std::to_string(s.sets_skipped.load()) + " skipped (G_DEBUG makes warnings fatal)").c_str()
                             : "",
              static_cast<unsigned long long>(s.swaps_taken.load()), static_cast<unsigned long long>(s.swaps_bad.load()),
              static_cast<unsigned long long>(s.swaps_unfit.load()));
  std::string by;
  for (const auto& w : s.warnings_by_element) by += " " + w.first + " " + std::to_string(w.second);
  std::printf("soak: bus warnings: %llu (%s )\n", static_cast<unsigned long long>(s.bus_warnings),
              by.empty() ? " none" : by.c_str());
  if (!v.summary.empty()) std::printf("soak: %s\n", v.summary.c_str());
  std::vector<std::string> failures = s.failures;
  failures.insert(failures.end(), v.failures.begin(), v.failures.end());
  if (s.frames_main == 0) failures.push_back("no frame reached the sink");
  else if (s.opt.pattern.empty() && s.dets == 0) failures.push_back("no detection in any frame");
  if (g_criticals) {
    std::lock_guard<std::mutex> lock(g_log_mutex);
    failures.push_back(std::to_string(g_criticals.load()) + " GLib critical(s), the first: " + g_first_critical);
  }
  for (const std::string& f : failures) std::printf("soak: FAIL: %s\n", f.c_str());
  if (failures.empty()) std::printf("soak: PASS\n");
  gst_deinit();
  return failures.empty() ? 0 : 1;
}
