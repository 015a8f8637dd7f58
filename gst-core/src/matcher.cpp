#include "dtt/matcher.hpp"

#include "dtt/simd.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <climits>
#include <stdexcept>

namespace dtt {
namespace {

// Final candidates kept per template (the best grid scores), so a very low threshold cannot
// explode the pixel refinement.
constexpr size_t kMaxCandidatesPerTemplate = 256;
// Points below the threshold a position on the finest T-grid may score and still get a pixel
// search (the grid misses the best pixel by up to T/2).
constexpr float kGridMargin = 10.0f;
// Half-size of the neighbourhood on the finest grid over which a candidate must be the maximum.
constexpr int kPeak = 1;
// Templates matched together, and finest-grid rows per block: a block of the linearized
// memories (8 orientations x T*T rows x 16 grid rows) stays in L2 across the group.
constexpr size_t kGroupSize = 16;
constexpr int kRowBlock = 16;

struct Scratch {
  std::vector<uint16_t> acc;
  std::vector<uint16_t> window;
  std::vector<const uint8_t*> rows;
  std::vector<std::pair<int, int>> ranges;  // open finest-grid rows per template of a group
  std::vector<std::vector<std::pair<cv::Point, int>>> group_cells;  // candidates and grid scores
  int open_lo = 0, open_hi = -1;  // open rows of the template being scored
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
  if (ww <= 16) {
    // Narrow windows: one 16-byte read per feature and row (the maps are padded for it).
    thread_local std::vector<const uint8_t*> rows;
    rows.resize(t.features.size());
    uint16_t line[16];
    for (size_t i = 0; i < t.features.size(); ++i) {
      const Feature& f = t.features[i];
      rows[i] = lev.response[f.label].ptr<uint8_t>(y0 + f.y) + x0 + f.x;
    }
    const size_t stride = lev.response[0].step;  // every map of a level has the same layout
    for (int j = 0; j < hh; ++j) {
      if (j > 0)
        for (const uint8_t*& p : rows) p += stride;
      k.sumRows16(line, rows.data(), rows.size());
      std::copy(line, line + ww, &acc[static_cast<size_t>(j) * ww]);
    }
  } else {
    for (const Feature& f : t.features) {
      const cv::Mat& resp = lev.response[f.label];
      for (int j = 0; j < hh; ++j)
        k.accumulate(&acc[static_cast<size_t>(j) * ww], resp.ptr<uint8_t>(y0 + j + f.y) + x0 + f.x, ww);
    }
  }
  const int best = *std::max_element(acc.begin(), acc.end());
  // The spread maps make plateaus of equal scores: take the tied position nearest their centre.
  long sx = 0, sy = 0, n = 0;
  for (int j = 0; j < hh; ++j)
    for (int i = 0; i < ww; ++i)
      if (acc[static_cast<size_t>(j) * ww + i] == best) { sx += i; sy += j; ++n; }
  const double mx = static_cast<double>(sx) / n, my = static_cast<double>(sy) / n;
  double nearest = 1e30;
  for (int j = 0; j < hh; ++j)
    for (int i = 0; i < ww; ++i) {
      if (acc[static_cast<size_t>(j) * ww + i] != best) continue;
      const double d = (i - mx) * (i - mx) + (j - my) * (j - my);
      if (d < nearest) { nearest = d; bx = x0 + i; by = y0 + j; }
    }
  return best;
}

// Scores of `t` on the T-grid of `lev`, for grid rows gy0..gy1 (all columns), with the
// linearized memories: entry (gy - gy0) * grid_w + gx is the raw score at origin (gx*T, gy*T).
// Columns past the last valid one hold garbage from the next row (they would wrap) and must
// be ignored by the caller.
void scoreRows(const TemplateLevel& t, const LevelMaps& lev, int gy0, int gy1, const simd::Kernels& k,
               Scratch& s) {
  const int T = lev.T, gw = lev.grid_w;
  s.rows.clear();
  for (const Feature& f : t.features)
    s.rows.push_back(lev.linearRow(f.label, f.x % T, f.y % T) + (f.y / T + gy0) * gw + f.x / T);
  const size_t n = static_cast<size_t>(gy1 - gy0 + 1) * gw;
  s.acc.resize(n);
  k.sumRows(s.acc.data(), s.rows.data(), s.rows.size(), n);
}

// Largest of n values; compiled for several instruction sets (the scan of the finest grid is
// otherwise a scalar loop over every position of every template).
__attribute__((target_clones("avx2", "sse4.1", "default")))
uint16_t maxOf(const uint16_t* v, int n) {
  uint16_t m = 0;
  for (int i = 0; i < n; ++i) m = v[i] > m ? v[i] : m;
  return m;
}

struct Grid {
  int gx_max = -1, gy_max = -1;  // last origins where the template fits
  bool fits() const { return gx_max >= 0 && gy_max >= 0; }
};

Grid gridOf(const TemplateLevel& t, const LevelMaps& lev) {
  Grid g;
  if (t.width <= lev.size.width && t.height <= lev.size.height) {
    g.gx_max = (lev.size.width - t.width) / lev.T;
    g.gy_max = (lev.size.height - t.height) / lev.T;
  }
  return g;
}

// Coarser levels prune with their own gate; the finest grid lets positions within kGridMargin
// of the threshold through, since the pixel-accurate position can only score more.
float gateOf(int level, float threshold, float coarse) {
  return level == 0 ? std::max(0.0f, threshold - kGridMargin) : coarse;
}

// Coarse to fine, part 1: a dense pass on the coarsest grid tells whether, and on which rows,
// the template can reach the gate; each finer level down to level 1 is scored densely on the
// rows the coarser level left open (widened by the coarser grid's uncertainty). Returns the open
// rows of the finest grid, or false when the template leaves early.
bool openRows(const Template& tpl, const FeaturePyramid& pyr, float coarse, const simd::Kernels& k, Scratch& s,
              int& gy0_out, int& gy1_out) {
  const int L = static_cast<int>(pyr.levels.size());
  int y_lo = 0, y_hi = -1;  // open rows of the current level, in its pixels
  for (int l = L - 1; l >= 0; --l) {
    const TemplateLevel& tl = tpl.levels[l];
    const LevelMaps& lev = pyr.levels[l];
    const Grid g = gridOf(tl, lev);
    if (tl.features.empty() || !g.fits()) return false;
    const int T = lev.T, gw = lev.grid_w;
    int gy0 = 0, gy1 = g.gy_max;
    if (l < L - 1) {
      // Rows of the coarser level map to twice their position here, give or take the coarser T.
      const int spread = pyr.levels[l + 1].T + T / 2;
      gy0 = std::max(0, (2 * y_lo - spread) / T);
      gy1 = std::min(g.gy_max, (2 * y_hi + spread + T - 1) / T);
      if (gy0 > gy1) return false;
    }
    if (l == 0) {
      gy0_out = gy0;
      gy1_out = gy1;
      return true;
    }
    scoreRows(tl, lev, gy0, gy1, k, s);
    const uint16_t thr = static_cast<uint16_t>(std::max(1, rawThreshold(coarse, tl.features.size())));
    y_lo = INT32_MAX;
    y_hi = -1;
    for (int y = gy0; y <= gy1; ++y)
      if (maxOf(&s.acc[static_cast<size_t>(y - gy0) * gw], g.gx_max + 1) >= thr) {
        y_lo = std::min(y_lo, y * T);
        y_hi = y * T;
      }
    if (y_hi < 0) return false;
  }
  return false;
}

// Part 2: the finest grid on rows gy0..gy1 of one row block, scored densely; its local maxima
// above the gate are appended to `cells` (neighbours come from one extra row on each side).
void finestCandidates(const Template& tpl, const LevelMaps& lev, int gy0, int gy1, int gate_raw,
                      const simd::Kernels& k, Scratch& s, std::vector<std::pair<cv::Point, int>>& cells) {
  const TemplateLevel& tl = tpl.levels[0];
  const Grid g = gridOf(tl, lev);
  const int T = lev.T, gw = lev.grid_w;
  const int ry0 = std::max(0, gy0 - kPeak), ry1 = std::min(g.gy_max, gy1 + kPeak);
  scoreRows(tl, lev, ry0, ry1, k, s);
  const uint16_t thr = static_cast<uint16_t>(std::max(1, gate_raw));
  auto at = [&](int x, int y) { return s.acc[static_cast<size_t>(y - ry0) * gw + x]; };
  constexpr int kBlock = 32;
  for (int y = gy0; y <= gy1; ++y) {
    const uint16_t* row = &s.acc[static_cast<size_t>(y - ry0) * gw];
    for (int x = 0; x <= g.gx_max; ++x) {
      if (x % kBlock == 0 && maxOf(row + x, std::min(kBlock, g.gx_max + 1 - x)) < thr) {
        x += kBlock - 1;  // nothing in this block reaches the gate
        continue;
      }
      const uint16_t v = row[x];
      if (v < thr) continue;
      // Keep local maxima of the finest grid (ties go to the first position).
      bool peak = true;
      for (int dy = -kPeak; dy <= kPeak && peak; ++dy)
        for (int dx = -kPeak; dx <= kPeak; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if ((!dx && !dy) || nx < 0 || nx > g.gx_max || ny < s.open_lo || ny > s.open_hi || ny < ry0 || ny > ry1)
            continue;
          const uint16_t u = at(nx, ny);
          if (u > v || (u == v && (ny < y || (ny == y && nx < x)))) { peak = false; break; }
        }
      if (peak) cells.emplace_back(cv::Point(x * T, y * T), v);
    }
  }
}

// Part 3: the best candidates of a template get a pixel-accurate position and the final score.
void refine(const Template& tpl, const LevelMaps& lev0, float threshold, std::vector<std::pair<cv::Point, int>>& cells,
            const simd::Kernels& k, Scratch& s) {
  if (cells.size() > kMaxCandidatesPerTemplate) {
    std::nth_element(cells.begin(), cells.begin() + kMaxCandidatesPerTemplate, cells.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    cells.resize(kMaxCandidatesPerTemplate);
  }
  const TemplateLevel& t0 = tpl.levels[0];
  for (const auto& cell : cells) {
    const cv::Point c = cell.first;
    int bx = c.x, by = c.y;
    // The finest grid is T apart, so the best pixel is within T/2 of a grid position.
    const int raw = scoreWindow(t0, lev0, c.x, c.y, std::max(1, lev0.T / 2), k, s.window, bx, by);
    if (raw < rawThreshold(threshold, t0.features.size())) continue;
    Match m;
    m.x = bx;
    m.y = by;
    m.score = percentOf(raw, t0.features.size());
    m.template_id = tpl.id;
    m.object_id = tpl.object_id;
    m.box = cv::Rect(bx + tpl.box.x, by + tpl.box.y, tpl.box.width, tpl.box.height);
    s.out.push_back(m);
  }
}

// A group of templates shares each row block of the finest level's linearized memories, so the
// dense pass reads them from cache instead of streaming the whole level once per template.
void matchGroup(const std::vector<const Template*>& group, const FeaturePyramid& pyr, float threshold, float coarse,
                const simd::Kernels& k, Scratch& s) {
  const LevelMaps& lev0 = pyr.levels[0];
  const size_t n = group.size();
  s.ranges.assign(n, {0, -1});
  int lo = INT32_MAX, hi = -1;
  for (size_t i = 0; i < n; ++i) {
    int a = 0, b = -1;
    if (openRows(*group[i], pyr, coarse, k, s, a, b)) {
      s.ranges[i] = {a, b};
      lo = std::min(lo, a);
      hi = std::max(hi, b);
    }
  }
  s.group_cells.resize(n);
  for (auto& c : s.group_cells) c.clear();
  for (int r0 = lo; r0 <= hi; r0 += kRowBlock) {
    const int r1 = std::min(hi, r0 + kRowBlock - 1);
    for (size_t i = 0; i < n; ++i) {
      const int a = std::max(r0, s.ranges[i].first), b = std::min(r1, s.ranges[i].second);
      if (a > b) continue;
      s.open_lo = s.ranges[i].first;
      s.open_hi = s.ranges[i].second;
      const TemplateLevel& t0 = group[i]->levels[0];
      finestCandidates(*group[i], lev0, a, b, rawThreshold(gateOf(0, threshold, coarse), t0.features.size()), k, s,
                       s.group_cells[i]);
    }
  }
  for (size_t i = 0; i < n; ++i)
    if (!s.group_cells[i].empty()) refine(*group[i], lev0, threshold, s.group_cells[i], k, s);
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
  if (!(opt.coarse_threshold >= 0 && opt.coarse_threshold <= 100))
    throw std::invalid_argument("coarse threshold must be 0..100");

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
  // Scratch buffers live per thread across calls: fresh ones every frame cost page faults.
  thread_local Scratch scratch;
  const size_t groups = (todo.size() + kGroupSize - 1) / kGroupSize;
  auto runGroup = [&](size_t gi, Scratch& s) {
    const std::vector<const Template*> group(todo.begin() + gi * kGroupSize,
                                             todo.begin() + std::min(todo.size(), (gi + 1) * kGroupSize));
    matchGroup(group, pyr, opt.threshold, opt.coarse_threshold, k, s);
  };
  if (opt.threads <= 1) {
    scratch.out.clear();
    for (size_t gi = 0; gi < groups; ++gi) runGroup(gi, scratch);
    all.swap(scratch.out);
  } else {
    tbb::enumerable_thread_specific<std::vector<Match>> found;
    tbb::task_arena arena(opt.threads);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, groups, 1), [&](const tbb::blocked_range<size_t>& r) {
        Scratch& s = scratch;
        s.out.clear();
        for (size_t gi = r.begin(); gi != r.end(); ++gi) runGroup(gi, s);
        std::vector<Match>& mine = found.local();
        mine.insert(mine.end(), s.out.begin(), s.out.end());
      });
    });
    for (const auto& v : found) all.insert(all.end(), v.begin(), v.end());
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
