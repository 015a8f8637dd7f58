#include "dtt/matcher.hpp"

#include "dtt/simd.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace dtt {
namespace {

// Candidates kept per template from the coarse search, so a low threshold cannot explode the
// refinement work.
constexpr size_t kMaxCandidatesPerTemplate = 32;

struct Scratch {
  std::vector<uint16_t> acc;
  std::vector<uint16_t> window;
  std::vector<std::pair<uint16_t, int>> cands;
  std::vector<Match> out;
};

int rawThreshold(float percent, size_t features) {
  return static_cast<int>(std::ceil(percent * kMaxResponse * static_cast<double>(features) / 100.0 - 1e-6));
}

float percentOf(int raw, size_t features) {
  return features ? 100.0f * raw / (kMaxResponse * static_cast<float>(features)) : 0.0f;
}

// Dense scoring of `t` over the window [cx-r, cx+r] x [cy-r, cy+r] (clipped to where the template
// fits); returns the best raw score and its position (centre of the tied maxima).
int scoreWindow(const TemplateLevel& t, const LevelMaps& lev, int cx, int cy, int r,
                const simd::Kernels& k, std::vector<uint16_t>& acc, int& bx, int& by) {
  const int x0 = std::max(0, cx - r), x1 = std::min(lev.size.width - t.width, cx + r);
  const int y0 = std::max(0, cy - r), y1 = std::min(lev.size.height - t.height, cy + r);
  if (x0 > x1 || y0 > y1) return -1;
  const int ww = x1 - x0 + 1, hh = y1 - y0 + 1;
  acc.assign(static_cast<size_t>(ww) * hh, 0);
  for (const Feature& f : t.features) {
    const cv::Mat& resp = lev.response[f.label];
    for (int j = 0; j < hh; ++j)
      k.accumulate(&acc[static_cast<size_t>(j) * ww], resp.ptr<uint8_t>(y0 + j + f.y) + x0 + f.x, ww);
  }
  const int best = *std::max_element(acc.begin(), acc.end());
  long sx = 0, sy = 0, n = 0;
  for (int j = 0; j < hh; ++j)
    for (int i = 0; i < ww; ++i)
      if (acc[static_cast<size_t>(j) * ww + i] == best) { sx += i; sy += j; ++n; }
  bx = x0 + static_cast<int>(std::lround(static_cast<double>(sx) / n));
  by = y0 + static_cast<int>(std::lround(static_cast<double>(sy) / n));
  return best;
}

void matchTemplate(const Template& tpl, const FeaturePyramid& pyr, float threshold,
                   const simd::Kernels& k, Scratch& s) {
  const int L = static_cast<int>(pyr.levels.size());
  const LevelMaps& top = pyr.levels[L - 1];
  const TemplateLevel& tl = tpl.levels[L - 1];
  const size_t F = tl.features.size();
  if (F == 0 || tl.width > top.size.width || tl.height > top.size.height) return;
  const int T = top.T;
  const int gx_max = (top.size.width - tl.width) / T;
  const int gy_max = (top.size.height - tl.height) / T;
  const int gw = top.grid_w;
  const size_t n = static_cast<size_t>(gy_max + 1) * gw;
  s.acc.assign(n, 0);
  for (const Feature& f : tl.features) {
    const uint8_t* mem = top.linearRow(f.label, f.x % T, f.y % T) + (f.y / T) * gw + f.x / T;
    k.accumulate(s.acc.data(), mem, n);
  }
  const int raw_thr = std::max(1, rawThreshold(threshold, F));
  s.cands.clear();
  const uint16_t* a = s.acc.data();
  for (int gy = 0; gy <= gy_max; ++gy)
    for (int gx = 0; gx <= gx_max; ++gx) {
      const int v = a[gy * gw + gx];
      if (v < raw_thr) continue;
      // Local maximum on the grid (ties go to the first position), within valid positions only.
      bool peak = true;
      for (int dy = -1; dy <= 1 && peak; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = gx + dx, ny = gy + dy;
          if ((!dx && !dy) || nx < 0 || ny < 0 || nx > gx_max || ny > gy_max) continue;
          const int u = a[ny * gw + nx];
          if (u > v || (u == v && (ny * gw + nx) < (gy * gw + gx))) { peak = false; break; }
        }
      if (peak) s.cands.emplace_back(static_cast<uint16_t>(v), gy * gw + gx);
    }
  if (s.cands.size() > kMaxCandidatesPerTemplate) {
    std::partial_sort(s.cands.begin(), s.cands.begin() + kMaxCandidatesPerTemplate, s.cands.end(),
                      [](const auto& p, const auto& q) { return p.first > q.first; });
    s.cands.resize(kMaxCandidatesPerTemplate);
  }
  for (const auto& c : s.cands) {
    int x = (c.second % gw) * T, y = (c.second / gw) * T;
    int raw = c.first;
    size_t feats = F;
    bool ok = true;
    for (int l = L - 2; l >= 0 && ok; --l) {
      const TemplateLevel& t = tpl.levels[l];
      const int r = pyr.levels[l + 1].T + 1;
      int bx = 0, by = 0;
      raw = scoreWindow(t, pyr.levels[l], 2 * x, 2 * y, r, k, s.window, bx, by);
      feats = t.features.size();
      ok = raw >= 0 && !t.features.empty() && raw >= rawThreshold(threshold, feats);
      x = bx;
      y = by;
    }
    if (!ok) continue;
    Match m;
    m.x = x;
    m.y = y;
    m.score = percentOf(raw, feats);
    m.template_id = tpl.id;
    m.object_id = tpl.object_id;
    m.box = cv::Rect(x + tpl.box.x, y + tpl.box.y, tpl.box.width, tpl.box.height);
    s.out.push_back(m);
  }
}

}  // namespace

Matcher::Matcher(std::shared_ptr<const Model> model) : model_(std::move(model)) {
  if (!model_) throw std::invalid_argument("no model");
}

float Matcher::scoreAt(const TemplateLevel& t, const LevelMaps& level, int x, int y) {
  if (x < 0 || y < 0 || x + t.width > level.size.width || y + t.height > level.size.height) return -1;
  int sum = 0;
  for (const Feature& f : t.features) sum += level.response[f.label].at<uint8_t>(y + f.y, x + f.x);
  return percentOf(sum, t.features.size());
}

std::vector<Match> Matcher::match(const FeaturePyramid& pyr, const MatchOptions& opt,
                                  MatchTimings* timings) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Model& m = *model_;
  if (!pyr.params.sameMaps(m.params) || pyr.levels.size() != m.params.T.size())
    throw std::invalid_argument("the feature pyramid was built with other parameters than the model's");
  if (!(opt.threshold >= 0 && opt.threshold <= 100)) throw std::invalid_argument("threshold must be 0..100");

  std::vector<const Template*> todo;
  todo.reserve(m.templates.size());
  for (const Template& t : m.templates) {
    if (t.levels.size() != pyr.levels.size()) continue;
    if (!opt.objects.empty() &&
        std::find(opt.objects.begin(), opt.objects.end(), t.object_id) == opt.objects.end())
      continue;
    todo.push_back(&t);
  }

  const simd::Kernels& k = simd::kernels();
  std::vector<Match> all;
  if (opt.threads <= 1) {
    Scratch s;
    for (const Template* t : todo) matchTemplate(*t, pyr, opt.threshold, k, s);
    all = std::move(s.out);
  } else {
    tbb::enumerable_thread_specific<Scratch> scratch;
    tbb::task_arena arena(opt.threads);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, todo.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
        Scratch& s = scratch.local();
        for (size_t i = r.begin(); i != r.end(); ++i) matchTemplate(*todo[i], pyr, opt.threshold, k, s);
      });
    });
    for (Scratch& s : scratch) all.insert(all.end(), s.out.begin(), s.out.end());
  }
  std::sort(all.begin(), all.end(), [](const Match& a, const Match& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.template_id != b.template_id) return a.template_id < b.template_id;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  if (opt.max_detections > 0 && all.size() > static_cast<size_t>(opt.max_detections))
    all.resize(opt.max_detections);
  if (timings)
    timings->matching_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return all;
}

std::vector<Match> Matcher::detect(const cv::Mat& image, const MatchOptions& options) const {
  auto pyr = buildPyramid(image, model_->params);
  return match(*pyr, options);
}

}  // namespace dtt
