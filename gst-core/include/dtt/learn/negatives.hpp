// Negatives for discriminative training (DTT, Rios-Cabrera & Tuytelaars 2013): windows of
// background images that contain none of the objects, seen exactly as matching sees a frame, as
// the level-0 spread orientation bitmask of the model's pyramid parameters.
#pragma once

#include "dtt/params.hpp"
#include "dtt/types.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace dtt::learn {

struct NegativeOptions {
  int windows = 10000;   // window origins sampled over all images, area-weighted
  int max_images = 100;  // at most this many images (evenly spaced over the sorted sources)
  int frames_per_video = 8;
  int max_side = 640;    // larger images are shrunk to this longer side (frames are VGA-like)
  uint32_t seed = 1;
};

// The pool: per pyramid level and image the spread bitmask (level l is the 2^l times smaller
// image, spread over T[l], as in a FeaturePyramid), and the window origins (image, x, y) at level
// 0; at level l a window's origin is (x >> l, y >> l).
struct NegativePool {
  Params params;
  uint64_t key = 0;  // of the parameters, the options and the sources' bytes (cache key)
  std::vector<std::string> names;               // where each image came from ("file" or "file#frame")
  std::vector<std::vector<cv::Mat>> spread;     // [level][image], CV_8U, continuous
  struct Window {
    int image, x, y;
  };
  std::vector<Window> windows;
  int levels() const { return static_cast<int>(spread.size()); }
  size_t images() const { return spread.empty() ? 0 : spread[0].size(); }
};

// Thrown when a source is missing or unreadable, or when no image could be read.
class NegativeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The default sources: the photos and videos of the Debian package opencv-doc.
std::string defaultNegativeFolder();
// Files and folders (their image and video files, sorted, not recursive) in a stable order.
std::vector<std::string> listNegativeSources(const std::vector<std::string>& paths);

using NegativeProgress = std::function<void(int done, int total)>;

// Builds the pool from `paths` (files or folders). Throws NegativeError naming the path.
NegativePool buildNegativePool(const std::vector<std::string>& paths, const Params& params,
                               const NegativeOptions& options = NegativeOptions(),
                               const NegativeProgress& progress = nullptr);

// The pool from the cache folder when a file there has the same key, else built and saved there
// (atomically). A damaged cache file is rebuilt; `note` (optional) says which happened.
NegativePool cachedNegativePool(const std::vector<std::string>& paths, const Params& params,
                                const NegativeOptions& options, const std::string& cache_dir,
                                const NegativeProgress& progress = nullptr, std::string* note = nullptr);
// $XDG_CACHE_HOME/gst-dtt, else ~/.cache/gst-dtt, else /tmp/gst-dtt-cache.
std::string defaultCacheFolder();

void saveNegativePool(const NegativePool& pool, const std::string& path);
// Throws NegativeError naming the file on anything but an intact pool file.
NegativePool loadNegativePool(const std::string& path);

// Throws std::invalid_argument, the message starting with `who`, unless the pool has windows and
// the first `levels` pyramid levels of `params` with the same spreading (what the learning
// stages need of it).
void requirePoolFor(const NegativePool& pool, const Params& params, int levels, const char* who);

// Whether a template level of extent w x h fits at window `k` on pyramid level `l`.
inline bool fits(const NegativePool& pool, size_t k, int l, int w, int h) {
  const NegativePool::Window& win = pool.windows[k];
  const cv::Mat& s = pool.spread[l][win.image];
  return (win.x >> l) + w <= s.cols && (win.y >> l) + h <= s.rows;
}
// Template level `l` ANDed with window `k` (it must fit), graded as matching scores it: out[i] is
// the LINE-2D response (0..4, simd::responseOf) of feature i to the window's spread bitmask at
// the feature's place.
void andWindow(const NegativePool& pool, size_t k, int l, const TemplateLevel& level, uint8_t* out);

}  // namespace dtt::learn
