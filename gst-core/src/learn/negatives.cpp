#include "dtt/learn/negatives.hpp"

#include "dtt/atomic_file.hpp"
#include "dtt/gradient.hpp"
#include "dtt/simd.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;

namespace dtt::learn {
namespace {

constexpr char kMagic[8] = {'D', 'T', 'T', 'N', 'E', 'G', 'P', 'L'};
constexpr uint32_t kPoolVersion = 1;

bool hasExtension(const std::string& p, std::initializer_list<const char*> exts) {
  std::string e = fs::path(p).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* x : exts)
    if (e == x) return true;
  return false;
}
bool isVideo(const std::string& p) { return hasExtension(p, {".avi", ".mp4", ".mkv", ".mov", ".webm", ".mpg"}); }
bool isImage(const std::string& p) {
  return hasExtension(p, {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm"});
}

// FNV-1a, 64 bits: a cache key, not a security measure.
struct Hash {
  uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, size_t n) {
    for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<const uint8_t*>(p)[i]) * 1099511628211ull;
  }
  template <class T>
  void value(const T& v) { bytes(&v, sizeof v); }
};

uint64_t poolKey(const std::vector<std::string>& files, const Params& p, const NegativeOptions& o) {
  Hash h;
  h.value(kPoolVersion);
  h.value(p.weak_threshold);
  h.value(p.vote_min);
  h.value(p.blur_ksize);
  for (int t : p.T) h.value(t);
  h.value(o.windows);
  h.value(o.max_images);
  h.value(o.frames_per_video);
  h.value(o.max_side);
  h.value(o.seed);
  std::vector<char> buf(1 << 16);
  for (const std::string& f : files) {
    h.bytes(f.data(), f.size());
    std::ifstream in(f, std::ios::binary);
    if (!in) throw NegativeError(f + ": cannot read");
    while (in.read(buf.data(), static_cast<std::streamsize>(buf.size())) || in.gcount() > 0)
      h.bytes(buf.data(), static_cast<size_t>(in.gcount()));
  }
  return h.h;
}

// One image or one frame of a video.
struct Item {
  std::string file;
  int frame = -1;  // -1: a still image
};

// Reads items in order; the frames of one video come in increasing order, so one decoder walks
// through each video once, keeping only the frames asked for.
class ItemReader {
 public:
  cv::Mat read(const Item& it) {
    if (it.frame < 0) return cv::imread(it.file, cv::IMREAD_COLOR);
    if (file_ != it.file || pos_ > it.frame) {
      cap_.open(it.file);
      file_ = it.file;
      pos_ = 0;
    }
    cv::Mat f;
    while (cap_.isOpened() && pos_ <= it.frame) {
      if (!cap_.read(f)) return cv::Mat();
      ++pos_;
    }
    return f;
  }

 private:
  cv::VideoCapture cap_;
  std::string file_;
  int pos_ = 0;
};

}  // namespace

std::string defaultNegativeFolder() { return "/usr/share/doc/opencv-doc/examples/data"; }

std::string defaultCacheFolder() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/gst-dtt";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/gst-dtt";
  return "/tmp/gst-dtt-cache";
}

std::vector<std::string> listNegativeSources(const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> in_dir;
      for (const auto& e : fs::directory_iterator(p, ec))
        if (e.is_regular_file() && (isImage(e.path().string()) || isVideo(e.path().string())))
          in_dir.push_back(e.path().string());
      if (ec) throw NegativeError(p + ": cannot list the folder: " + ec.message());
      std::sort(in_dir.begin(), in_dir.end());
      out.insert(out.end(), in_dir.begin(), in_dir.end());
    } else if (fs::is_regular_file(p, ec)) {
      out.push_back(p);
    } else {
      throw NegativeError(p + ": no such file or folder");
    }
  }
  if (out.empty()) throw NegativeError("no image or video files in the negative sources");
  return out;
}

NegativePool buildNegativePool(const std::vector<std::string>& paths, const Params& params,
                               const NegativeOptions& options, const NegativeProgress& progress) {
  const std::string err = params.validate();
  if (!err.empty()) throw std::invalid_argument(err);
  if (options.windows < 1 || options.max_images < 1 || options.frames_per_video < 1 || options.max_side < 16)
    throw std::invalid_argument("negative pool options must be positive (max_side >= 16)");
  const std::vector<std::string> files = listNegativeSources(paths);
  NegativePool pool;
  pool.params = params;
  pool.key = poolKey(files, params, options);
  std::vector<Item> items;
  for (const std::string& f : files) {
    if (!isVideo(f)) {
      items.push_back({f, -1});
      continue;
    }
    cv::VideoCapture cap(f);
    const int n = cap.isOpened() ? static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT)) : 0;
    for (int k = 0; k < options.frames_per_video && n > 0; ++k)
      items.push_back({f, static_cast<int>(static_cast<int64_t>(k) * n / options.frames_per_video)});
  }
  // Evenly spaced over the sources when there are more than max_images.
  std::vector<Item> chosen;
  const size_t want = std::min(items.size(), static_cast<size_t>(options.max_images));
  for (size_t k = 0; k < want; ++k) chosen.push_back(items[k * items.size() / want]);
  ItemReader reader;
  cv::Mat quantized;
  for (size_t k = 0; k < chosen.size(); ++k) {
    cv::Mat img = reader.read(chosen[k]);
    if (progress) progress(static_cast<int>(k + 1), static_cast<int>(chosen.size()));
    if (img.empty()) continue;  // an unreadable file among many is skipped (and not counted)
    const int side = std::max(img.cols, img.rows);
    if (side > options.max_side) {
      cv::Mat small;
      const double f = static_cast<double>(options.max_side) / side;
      cv::resize(img, small, cv::Size(), f, f, cv::INTER_AREA);
      img = small;
    }
    pool.spread.resize(params.T.size());
    for (size_t l = 0; l < params.T.size(); ++l) {  // the levels of FeaturePyramid, image pyramid and all
      if (l > 0) {
        cv::Mat down;
        cv::pyrDown(img, down);
        img = down;
      }
      quantizedOrientations(img, params.blur_ksize, params.weak_threshold, params.vote_min, quantized);
      cv::Mat s;
      spread(quantized, params.T[l], s);
      pool.spread[l].push_back(s.isContinuous() ? s : s.clone());
    }
    pool.names.push_back(chosen[k].frame < 0 ? chosen[k].file : chosen[k].file + "#" + std::to_string(chosen[k].frame));
  }
  if (pool.images() == 0) throw NegativeError("none of the negative sources could be read as an image");
  // Window origins, area-weighted over the images, so that every pixel is equally likely.
  std::vector<double> area;
  for (const cv::Mat& s : pool.spread[0]) area.push_back(static_cast<double>(s.total()));
  std::mt19937 rng(options.seed);
  std::discrete_distribution<int> pick(area.begin(), area.end());
  for (int k = 0; k < options.windows; ++k) {
    const int i = pick(rng);
    const cv::Mat& s = pool.spread[0][i];
    pool.windows.push_back({i, std::uniform_int_distribution<int>(0, s.cols - 1)(rng),
                            std::uniform_int_distribution<int>(0, s.rows - 1)(rng)});
  }
  return pool;
}

void andWindow(const NegativePool& pool, size_t k, int l, const TemplateLevel& level, uint8_t* out) {
  const NegativePool::Window& w = pool.windows[k];
  const cv::Mat& s = pool.spread[l][w.image];
  const int x = w.x >> l, y = w.y >> l;
  for (size_t i = 0; i < level.features.size(); ++i) {
    const Feature& f = level.features[i];
    out[i] = simd::responseOf(f.label, s.at<uint8_t>(y + f.y, x + f.x));
  }
}

// File: magic[8], version u32, key u64, level count u32 and T per level u32, image count u32,
// window count u32; per image its name, then per level rows u32, cols u32, compressed size u32
// and zlib bytes; then the windows (3 x i32 each); last the CRC-32 of everything before it.
void saveNegativePool(const NegativePool& pool, const std::string& path) {
  std::vector<char> b(kMagic, kMagic + 8);
  auto put = [&b](const void* p, size_t n) { b.insert(b.end(), static_cast<const char*>(p), static_cast<const char*>(p) + n); };
  auto u32 = [&put](uint32_t v) { put(&v, 4); };
  u32(kPoolVersion);
  put(&pool.key, 8);
  u32(static_cast<uint32_t>(pool.levels()));
  for (int l = 0; l < pool.levels(); ++l) u32(static_cast<uint32_t>(pool.params.T.at(static_cast<size_t>(l))));
  u32(static_cast<uint32_t>(pool.images()));
  u32(static_cast<uint32_t>(pool.windows.size()));
  for (size_t i = 0; i < pool.images(); ++i) {
    u32(static_cast<uint32_t>(pool.names[i].size()));
    put(pool.names[i].data(), pool.names[i].size());
    for (int l = 0; l < pool.levels(); ++l) {
      const cv::Mat& s = pool.spread[l][i];
      u32(static_cast<uint32_t>(s.rows));
      u32(static_cast<uint32_t>(s.cols));
      uLongf n = compressBound(static_cast<uLong>(s.total()));
      std::vector<Bytef> z(n);
      if (compress2(z.data(), &n, s.data, static_cast<uLong>(s.total()), 6) != Z_OK)
        throw NegativeError(path + ": cannot compress the pool");
      u32(static_cast<uint32_t>(n));
      put(z.data(), n);
    }
  }
  for (const NegativePool::Window& w : pool.windows) {
    const int32_t v[3] = {w.image, w.x, w.y};
    put(v, sizeof v);
  }
  u32(static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(b.size()))));
  try {
    writeFileAtomically(path, {&b});
  } catch (const std::runtime_error& e) {
    throw NegativeError(e.what());
  }
}

NegativePool loadNegativePool(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw NegativeError(path + ": cannot open");
  const std::vector<char> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto fail = [&path](const std::string& why) { throw NegativeError(path + ": not a usable negative pool: " + why); };
  if (b.size() < 40 || std::memcmp(b.data(), kMagic, 8) != 0) fail("bad magic or too short");
  uint32_t crc;
  std::memcpy(&crc, b.data() + b.size() - 4, 4);
  if (crc != static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(b.size() - 4))))
    fail("checksum mismatch");
  size_t at = 8;
  const size_t end = b.size() - 4;
  auto get = [&](void* p, size_t n) {
    if (n > end - at) fail("ends early");
    std::memcpy(p, b.data() + at, n);
    at += n;
  };
  auto u32 = [&get]() { uint32_t v; get(&v, 4); return v; };
  if (u32() != kPoolVersion) fail("version not supported");
  NegativePool pool;
  get(&pool.key, 8);
  const uint32_t levels = u32();
  if (levels < 1 || levels > static_cast<uint32_t>(kMaxLevels)) fail("bad level count");
  pool.params.T.clear();
  for (uint32_t l = 0; l < levels; ++l) pool.params.T.push_back(static_cast<int>(u32()));
  const uint32_t images = u32(), windows = u32();
  pool.spread.resize(levels);
  for (uint32_t i = 0; i < images; ++i) {
    const uint32_t name_len = u32();
    if (name_len > 4096) fail("bad name");
    std::string name(name_len, '\0');
    get(name.data(), name_len);
    pool.names.push_back(name);
    for (uint32_t l = 0; l < levels; ++l) {
      const uint32_t rows = u32(), cols = u32(), zn = u32();
      if (rows == 0 || cols == 0 || rows > 1u << 14 || cols > 1u << 14) fail("bad image size");
      if (zn > end - at) fail("ends early");
      cv::Mat s(static_cast<int>(rows), static_cast<int>(cols), CV_8U);
      uLongf n = static_cast<uLongf>(s.total());
      if (uncompress(s.data, &n, reinterpret_cast<const Bytef*>(b.data() + at), zn) != Z_OK || n != s.total())
        fail("image " + std::to_string(i) + " does not decompress");
      at += zn;
      pool.spread[l].push_back(s);
    }
  }
  for (uint32_t k = 0; k < windows; ++k) {
    int32_t v[3];
    get(v, sizeof v);
    if (v[0] < 0 || v[0] >= static_cast<int32_t>(images) || v[1] < 0 || v[2] < 0 ||
        v[1] >= pool.spread[0][v[0]].cols || v[2] >= pool.spread[0][v[0]].rows)
      fail("window " + std::to_string(k) + " lies outside its image");
    pool.windows.push_back({v[0], v[1], v[2]});
  }
  if (at != end) fail("unexpected bytes at the end");
  return pool;
}

NegativePool cachedNegativePool(const std::vector<std::string>& paths, const Params& params,
                                const NegativeOptions& options, const std::string& cache_dir,
                                const NegativeProgress& progress, std::string* note) {
  const uint64_t key = poolKey(listNegativeSources(paths), params, options);
  char name[40];
  std::snprintf(name, sizeof name, "negatives-%016llx.pool", static_cast<unsigned long long>(key));
  const std::string path = cache_dir + "/" + name;
  if (note) note->clear();
  std::error_code ec;
  if (fs::exists(path, ec)) {
    try {
      NegativePool pool = loadNegativePool(path);
      if (pool.key == key) {
        pool.params = params;
        if (note) *note = "loaded from " + path;
        return pool;
      }
      if (note) *note = path + " has another key: rebuilt";
    } catch (const NegativeError& e) {
      if (note) *note = std::string(e.what()) + ": rebuilt";
    }
  }
  NegativePool pool = buildNegativePool(paths, params, options, progress);
  fs::create_directories(cache_dir, ec);
  try {
    saveNegativePool(pool, path);
    if (note && note->empty()) *note = "built and saved to " + path;
  } catch (const NegativeError& e) {  // a cache that cannot be written costs time, not results
    if (note) *note = std::string("built; not cached: ") + e.what();
  }
  return pool;
}

void requirePoolFor(const NegativePool& pool, const Params& params, int levels, const char* who) {
  if (pool.windows.empty() || pool.levels() < levels)
    throw std::invalid_argument(std::string(who) + ": the negative pool lacks the model's pyramid levels");
  for (int l = 0; l < levels; ++l)
    if (pool.params.T.size() <= static_cast<size_t>(l) || params.T.size() <= static_cast<size_t>(l) ||
        pool.params.T[l] != params.T[l])
      throw std::invalid_argument(std::string(who) + ": the negative pool was built with other spreading than the model's");
}

}  // namespace dtt::learn
