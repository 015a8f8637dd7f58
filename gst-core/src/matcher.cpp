#include "dtt/matcher.hpp"

#include "dtt/color.hpp"
#include "dtt/simd.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <climits>
#include <cstring>
#include <initializer_list>
#include <stdexcept>

namespace dtt {
namespace {

// A template level as the matcher reads it: its features in the matcher's packed block.
struct FeatureSpan {
  const Feature* p = nullptr;
  size_t n = 0;
  const Feature* begin() const { return p; }
  const Feature* end() const { return p + n; }
  const Feature* data() const { return p; }
  size_t size() const { return n; }
  bool empty() const { return n == 0; }
  const Feature& operator[](size_t i) const { return p[i]; }
};
struct LevelView {
  FeatureSpan features;
  int width = 0, height = 0;
};

}  // namespace

// Every template's features copied into one block in the order the matcher visits templates
// (each cascade's members, then the other templates in model order), whatever order the model's
// vectors were allocated in, and the coarsest levels ahead of the finer ones: every template's
// coarsest level is scored each frame, the finer ones only for candidates. The block then streams
// through the cache (and the TLB) instead of hopping over the heap.
struct PackedTemplates {
  std::vector<Feature> features;
  std::vector<LevelView> views;     // per template its levels, consecutive
  std::vector<size_t> first_view;  // per template, where its levels start in `views`
  // Per template what picks it for a frame, so choosing them reads no Template.
  std::vector<int> object_id, level_count;
  std::vector<uint8_t> in_cascade;       // matched through a cascade, not exhaustively
  std::vector<cv::Point> anchor_cells;   // anchorCells() of each template

  explicit PackedTemplates(const Model& m) {
    in_cascade.assign(m.templates.size(), 0);
    std::vector<int> order;  // visit order (validateCascades: every member once)
    order.reserve(m.templates.size());
    for (const Cascade& c : m.cascades)
      for (int id : c.members)
        if (!in_cascade[id]) {
          in_cascade[id] = 1;
          order.push_back(id);
        }
    for (size_t i = 0; i < m.templates.size(); ++i)
      if (!in_cascade[i]) order.push_back(static_cast<int>(i));
    size_t total = 0, levels = 0;
    for (const Template& t : m.templates) {
      levels += t.levels.size();
      for (const TemplateLevel& l : t.levels) total += l.features.size();
    }
    features.reserve(total);
    views.resize(levels);
    first_view.resize(m.templates.size());
    object_id.resize(m.templates.size());
    level_count.resize(m.templates.size());
    size_t next_view = 0;
    for (int id : order) {
      const Template& t = m.templates[id];
      first_view[id] = next_view;
      next_view += t.levels.size();
      object_id[id] = t.object_id;
      level_count[id] = static_cast<int>(t.levels.size());
    }
    auto pack = [&](int id, size_t l) {
      const TemplateLevel& tl = m.templates[id].levels[l];
      LevelView& v = views[first_view[id] + l];
      v.features.p = features.data() + features.size();  // reserved: no reallocation
      v.features.n = tl.features.size();
      v.width = tl.width;
      v.height = tl.height;
      features.insert(features.end(), tl.features.begin(), tl.features.end());
    };
    for (int id : order)
      for (size_t l = 0; l < m.templates[id].levels.size(); ++l) pack(id, l);
    for (const Template& t : m.templates) anchor_cells.push_back(anchorCells(t, m.params));
  }
};

namespace {

// MatchOptions::cascade_best's largest value (a window's count is a byte).
constexpr int kMaxCascadeBest = 64;

// Final candidates kept per template (the best grid scores), so a very low threshold cannot
// explode the pixel refinement.
constexpr size_t kMaxCandidatesPerTemplate = 256;
// Templates per parallel task.
constexpr size_t kGroupSize = 64;

// Spare cells before and after the scratch grids.
constexpr size_t kScratchPad = 16;

using Span = simd::Span;  // grid row y and its columns x0..x1

// A cascade member's coarsest-level candidate, by the window its anchor falls in.
struct WindowCandidate {
  float margin;     // coarse score over the member's coarse gate, points
  uint32_t member;  // index into the cascade's members
  cv::Point cell;   // the candidate, coarsest-level pixels
  int raw;          // its raw coarse score
};

struct Scratch {
  std::vector<uint16_t> window;
  // scoreWindow's feature rows and column block. Here rather than thread_local: in the shared
  // library every thread_local access is a call to __tls_get_addr, once a candidate window.
  std::vector<const uint8_t*> window_rows;
  std::vector<uint16_t> window_block;
  std::vector<size_t> offsets;  // the pixel search's, per feature (windowOffsets)
  std::vector<const uint8_t*> base;
  std::vector<uint8_t> labels;  // the features' labels, for scoring from spread bitmasks
  // Grid of the level being searched: `mark[i] == gen` when cell i is to be (or was) scored;
  // `score` holds the raw scores of the scored cells. Stamps save clearing the grid per template.
  std::vector<uint8_t> mark;
  std::vector<uint16_t> score;
  uint8_t gen = 0;
  // Cell i is at [kScratchPad + i] of both: neighbourhood reads may run a little before or after.
  uint8_t* markAt(size_t i) { return &mark[kScratchPad + i]; }
  uint16_t* scoreAt(size_t i) { return &score[kScratchPad + i]; }
  // The level's spans are the first span_count: the buffer only grows, so refilling it per level
  // pass costs no clearing.
  std::vector<Span> spans;
  size_t span_count = 0;
  void setSpans(std::initializer_list<Span> l) {
    if (spans.size() < l.size()) spans.resize(l.size());
    std::copy(l.begin(), l.end(), spans.begin());
    span_count = l.size();
  }
  std::vector<int> row_lo, row_hi;  // marked columns per row of the grid being searched
  std::vector<Span> rows;           // the dense grid's rows, to scan
  std::vector<int32_t> found;       // the cells at the gate, x and y
  std::vector<std::pair<cv::Point, int>> cells;  // candidate grid cells and their raw scores
  std::vector<std::pair<cv::Point, int>> coarse;  // a group's coarsest-level candidates, template after template
  std::vector<size_t> coarse_end;                 // where each template's end in `coarse`
  std::vector<Match> out;
  // Cascades: the windows alive (x, y) and their partial scores, the bitmap of windows near a
  // passing one, and the counts per stage (MatchTimings). With MatchOptions::cascade_best: the
  // best candidates of each window and how many it holds, then those candidates member by member
  // (member i's at [member_start[i], member_start[i + 1]) of by_member).
  std::vector<cv::Point> alive;
  std::vector<float> partial;
  std::vector<uint8_t> near_survivor;
  std::vector<WindowCandidate> window_candidates;
  std::vector<uint8_t> window_held;
  std::vector<size_t> member_start, member_fill;
  std::vector<std::pair<cv::Point, int>> by_member;
  MatchTimings counts;
};

int rawThreshold(float percent, size_t features) {
  return static_cast<int>(std::ceil(percent * kMaxResponse * static_cast<double>(features) / 100.0 - 1e-6));
}

float percentOf(int raw, size_t features) {
  return features ? 100.0f * raw / (kMaxResponse * static_cast<float>(features)) : 0.0f;
}

// Where each feature of `t` reads the spread bitmask of `lev`, relative to the window origin.
void windowOffsets(const LevelView& t, const LevelMaps& lev, std::vector<size_t>& off, std::vector<uint8_t>& labels) {
  const size_t stride = lev.spread.step;
  off.resize(t.features.size());
  labels.resize(t.features.size());
  for (size_t i = 0; i < t.features.size(); ++i) {
    const Feature& f = t.features[i];
    off[i] = static_cast<size_t>(f.y) * stride + static_cast<size_t>(f.x);
    labels[i] = f.label;
  }
}

// Dense scoring of `t` over the window [cx-r, cx+r] x [cy-r, cy+r] (clipped to where the template
// fits), with `off` and `labels` from windowOffsets; returns the best raw score and, when it
// reaches `wanted`, its position (centre of the tied maxima).
int scoreWindow(const LevelView& t, const LevelMaps& lev, const std::vector<size_t>& off,
                const std::vector<uint8_t>& labels, int cx, int cy, int r, int wanted, const simd::Kernels& k,
                Scratch& s, int& bx, int& by) {
  std::vector<uint16_t>& acc = s.window;
  const int x0 = std::max(0, cx - r), x1 = std::min(lev.size.width - t.width, cx + r);
  const int y0 = std::max(0, cy - r), y1 = std::min(lev.size.height - t.height, cy + r);
  if (x0 > x1 || y0 > y1) return -1;
  const int ww = x1 - x0 + 1, hh = y1 - y0 + 1;
  acc.resize(static_cast<size_t>(ww) * hh);
  // Window sums straight from the bitmask (padded for it), 16 columns at a time: one byte a
  // pixel for all orientations stays in cache, where eight response maps would not.
  std::vector<const uint8_t*>& rows = s.window_rows;
  std::vector<uint16_t>& block = s.window_block;
  const size_t nf = off.size();
  rows.resize(nf);
  block.resize(16 * static_cast<size_t>(hh));
  const size_t stride = lev.spread.step;
  if (ww <= 8) {  // T <= 7: the narrow kernel packs rows, half the lookups of the 16-wide one
    const uint8_t* origin = lev.spread.data + static_cast<size_t>(y0) * stride + x0;
    for (size_t i = 0; i < nf; ++i) rows[i] = origin + off[i];
    k.sumSpreadWindow8(block.data(), rows.data(), labels.data(), nf, stride, static_cast<size_t>(hh));
    for (int j = 0; j < hh; ++j)
      std::copy_n(&block[8 * static_cast<size_t>(j)], ww, &acc[static_cast<size_t>(j) * ww]);
  }
  for (int c0 = 0; ww > 8 && c0 < ww; c0 += 16) {
    const uint8_t* origin = lev.spread.data + static_cast<size_t>(y0) * stride + x0 + c0;
    for (size_t i = 0; i < nf; ++i) rows[i] = origin + off[i];
    k.sumSpreadWindow16(block.data(), rows.data(), labels.data(), nf, stride, static_cast<size_t>(hh));
    const int cw = std::min(16, ww - c0);
    for (int j = 0; j < hh; ++j)
      std::copy_n(&block[16 * static_cast<size_t>(j)], cw, &acc[static_cast<size_t>(j) * ww + c0]);
  }
  const int best = *std::max_element(acc.begin(), acc.end());
  if (best < wanted) return best;  // most candidates: no position needed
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

struct Grid {
  int gx_max = -1, gy_max = -1;  // last origins where the template fits
  bool fits() const { return gx_max >= 0 && gy_max >= 0; }
};

Grid gridOf(const LevelView& t, const LevelMaps& lev) {
  Grid g;
  if (t.width <= lev.size.width && t.height <= lev.size.height) {
    g.gx_max = (lev.size.width - t.width) / lev.T;
    g.gy_max = (lev.size.height - t.height) / lev.T;
  }
  return g;
}

// Starts a fresh marking of a grid of `cells` cells.
void newMarks(Scratch& s, size_t cells) {
  const size_t need = cells + 2 * kScratchPad;  // span sums write up to 15 past the grid
  if (s.mark.size() < need) {
    s.mark.assign(need, 0);
    s.gen = 0;
  }
  if (s.score.size() < need) s.score.resize(need);
  if (++s.gen == 0) {
    std::fill(s.mark.begin(), s.mark.end(), 0);
    s.gen = 1;
  }
}

// Where each feature's linearized memory row starts for the grid's cell (0, 0). T is a
// compile-time constant here: the divisions by T, two per feature, were the single largest cost
// of the whole window search as hardware divides.
// With `spread`, the pointers go into the linearized spread bitmask instead (and `labels` gets
// the features' labels).
template <int T>
void basePointersT(const LevelView& t, const LevelMaps& lev, const uint8_t** base, bool spread, uint8_t* labels) {
  const int gw = lev.grid_w;
  if (spread) {
    for (const Feature& f : t.features) {
      const unsigned x = static_cast<uint16_t>(f.x), y = static_cast<uint16_t>(f.y);
      *base++ = lev.linearSpreadRow(static_cast<int>(x % T), static_cast<int>(y % T)) + (y / T) * gw + x / T;
      *labels++ = f.label;
    }
    return;
  }
  for (const Feature& f : t.features) {  // features lie right of and below the origin: unsigned
    const unsigned x = static_cast<uint16_t>(f.x), y = static_cast<uint16_t>(f.y);
    *base++ = lev.linearRow(f.label, static_cast<int>(x % T), static_cast<int>(y % T)) + (y / T) * gw + x / T;
  }
}

void basePointers(const LevelView& t, const LevelMaps& lev, Scratch& s, bool spread) {
  s.base.resize(t.features.size());
  s.labels.resize(t.features.size());
  const uint8_t** b = s.base.data();
  uint8_t* lb = s.labels.data();
  switch (lev.T) {  // Params::validate keeps T in 1..16
    case 1: basePointersT<1>(t, lev, b, spread, lb); break;
    case 2: basePointersT<2>(t, lev, b, spread, lb); break;
    case 3: basePointersT<3>(t, lev, b, spread, lb); break;
    case 4: basePointersT<4>(t, lev, b, spread, lb); break;
    case 5: basePointersT<5>(t, lev, b, spread, lb); break;
    case 6: basePointersT<6>(t, lev, b, spread, lb); break;
    case 7: basePointersT<7>(t, lev, b, spread, lb); break;
    case 8: basePointersT<8>(t, lev, b, spread, lb); break;
    case 9: basePointersT<9>(t, lev, b, spread, lb); break;
    case 10: basePointersT<10>(t, lev, b, spread, lb); break;
    case 11: basePointersT<11>(t, lev, b, spread, lb); break;
    case 12: basePointersT<12>(t, lev, b, spread, lb); break;
    case 13: basePointersT<13>(t, lev, b, spread, lb); break;
    case 14: basePointersT<14>(t, lev, b, spread, lb); break;
    case 15: basePointersT<15>(t, lev, b, spread, lb); break;
    case 16: basePointersT<16>(t, lev, b, spread, lb); break;
    default: throw std::invalid_argument("spreading T must be 1..16");
  }
}

// Scores the spans of `t` with the linearized memories: cell (x, y) gets the raw score of the
// template's origin at (x*T, y*T) of the level, exact where it reaches `gate` (0: everywhere)
// and below `gate` elsewhere.
void scoreSpans(const LevelView& t, const LevelMaps& lev, const simd::Kernels& k, Scratch& s, uint16_t gate = 0) {
  const int gw = lev.grid_w;
  const size_t n = t.features.size();
  // Levels without response memories (level 0 of a deeper pyramid) look responses up from the
  // spread bitmask: a few more instructions per row, but one byte a cell to fetch instead of eight.
  const bool spread = lev.linear[0].empty();
  basePointers(t, lev, s, spread);
  if (spread) {
    // Runs of 8 cells, four to a kernel call (a span of the finest grid is mostly 5-7 cells).
    uint16_t* dst[4];
    size_t off[4], count = 0;
    for (const Span* sp = s.spans.data(); sp != s.spans.data() + s.span_count; ++sp)
      for (int x = sp->x0; x <= sp->x1; x += 8) {
        off[count] = static_cast<size_t>(sp->y) * gw + x;
        dst[count] = s.scoreAt(off[count]);
        if (++count == 4) {
          k.sumSpreadRuns8(dst, off, count, s.base.data(), s.labels.data(), n);
          count = 0;
        }
      }
    if (count) k.sumSpreadRuns8(dst, off, count, s.base.data(), s.labels.data(), n);
    return;
  }
  for (const Span* sp = s.spans.data(); sp != s.spans.data() + s.span_count; ++sp) {
    const size_t off = static_cast<size_t>(sp->y) * gw + sp->x0;
    if (gate) k.sumRowsGated(s.scoreAt(off), s.base.data(), n, off, static_cast<size_t>(sp->x1 - sp->x0 + 1), gate);
    else k.sumRowsPadded(s.scoreAt(off), s.base.data(), n, off, static_cast<size_t>(sp->x1 - sp->x0 + 1));
  }
}

// Runs of marked cells, row by row, as spans (only within each row's marked extent), all rows in
// one call.
void collectSpans(int gy0, int gy1, int gw, const simd::Kernels& k, Scratch& s) {
  size_t room = 0;
  for (int y = gy0; y <= gy1; ++y)
    if (s.row_lo[y] <= s.row_hi[y]) room += static_cast<size_t>(s.row_hi[y] - s.row_lo[y] + 2) / 2;
  if (s.spans.size() < room) s.spans.resize(room);
  s.span_count = k.markedRuns(s.spans.data(), s.markAt(0), static_cast<size_t>(gw), s.row_lo.data(), s.row_hi.data(),
                              gy0, gy1, s.gen);  // padded reads
}

// Coarse to fine. The coarsest grid is scored whole; every cell there that reaches the coarse
// gate opens a window on the next finer grid, as wide as the coarser grid's uncertainty, and only
// the union of those windows is scored there, down to level 0. Windows from neighbouring
// candidates merge, so a level where nothing prunes costs one dense pass, not one per candidate.
// Level 0 keeps its local maxima within `margin` of the threshold. One level per call: `s.cells`
// holds the coarser level's candidates on entry (none for the coarsest) and this level's on exit;
// false when none are left. The coarsest level is scored on the grid's rows dense_y0..dense_y1
// only (clipped to the grid).
bool levelPass(const LevelView* tpl, const FeaturePyramid& pyr, int l, float threshold, float coarse, float margin,
               const simd::Kernels& k, Scratch& s, int dense_y0 = 0, int dense_y1 = INT_MAX) {
  const int L = static_cast<int>(pyr.levels.size());
  {
    const LevelView& tl = tpl[l];
    const LevelMaps& lev = pyr.levels[l];
    const Grid g = gridOf(tl, lev);
    if (tl.features.empty() || !g.fits()) {
      s.cells.clear();
      return false;
    }
    const int T = lev.T, gw = lev.grid_w;
    newMarks(s, static_cast<size_t>(gw) * lev.grid_h);
    s.row_lo.assign(lev.grid_h, INT32_MAX);
    s.row_hi.assign(lev.grid_h, -1);
    const bool dense = l == L - 1;
    int gy0 = std::max(0, dense_y0), gy1 = std::min(g.gy_max, dense_y1);
    if (dense) {
      if (gy0 > gy1) {
        s.cells.clear();
        return false;
      }
      // Rows are contiguous in the linearized memories: one span over all of them (the cells past
      // gx_max are scored too, cheaper than a short span per row, and skipped below).
      s.setSpans({Span{gy0, 0, (gy1 - gy0 + 1) * gw - 1}});
    } else {
      // A coarser cell at c (its pixels) holds the best position within T1/2 of it, that is
      // within T1 + 1 of 2c here; the nearest cell of this grid is within T/2 more.
      // The coarser grid's last cell may lie up to a coarse cell short of the last position
      // here, so windows from it run to this grid's end.
      const int T1 = pyr.levels[l + 1].T, rad = T1 + 1 + T / 2;
      const Grid g1 = gridOf(tpl[l + 1], pyr.levels[l + 1]);
      gy0 = INT32_MAX;
      gy1 = -1;
      for (const auto& c : s.cells) {
        const int px = 2 * c.first.x, py = 2 * c.first.y;
        const int x0 = std::max(0, (px - rad) / T), y0 = std::max(0, (py - rad) / T);
        const int x1 = c.first.x / T1 == g1.gx_max ? g.gx_max : std::min(g.gx_max, (px + rad + T - 1) / T);
        const int y1 = c.first.y / T1 == g1.gy_max ? g.gy_max : std::min(g.gy_max, (py + rad + T - 1) / T);
        if (x0 > x1 || y0 > y1) continue;
        for (int y = y0; y <= y1; ++y) {
          std::fill_n(s.markAt(static_cast<size_t>(y) * gw + x0), x1 - x0 + 1, s.gen);
          s.row_lo[y] = std::min(s.row_lo[y], x0);
          s.row_hi[y] = std::max(s.row_hi[y], x1);
        }
        gy0 = std::min(gy0, y0);
        gy1 = std::max(gy1, y1);
      }
      s.cells.clear();
      if (gy1 < 0) return false;
      collectSpans(gy0, gy1, gw, k, s);
    }
    const float gate = l == 0 ? std::max(0.0f, threshold - margin) : coarse;
    const uint16_t thr = static_cast<uint16_t>(std::max(1, rawThreshold(gate, tl.features.size())));
    scoreSpans(tl, lev, k, s, thr);  // only the cells at the gate need their exact scores
    // The cells at the gate, all spans in one call; on level 0 only the local maxima among the
    // scored cells within simd::kPeakRadius (ties go to the first position): the kernel drops those
    // a neighbour in their span beats, keepPeaks tests the rest. The dense grid is scanned row by
    // row, so that the cells past gx_max, which are no positions, are not.
    const Span* scan = s.spans.data();
    size_t scans = s.span_count, cells = 0;
    if (dense) {
      scans = static_cast<size_t>(gy1 - gy0) + 1;
      if (s.rows.size() < scans) s.rows.resize(scans);
      for (int y = gy0; y <= gy1; ++y) s.rows[y - gy0] = Span{y, 0, g.gx_max};
      scan = s.rows.data();
      cells = scans * static_cast<size_t>(g.gx_max + 1);
    } else {
      for (size_t i = 0; i < scans; ++i) cells += static_cast<size_t>(scan[i].x1 - scan[i].x0 + 1);
    }
    if (s.found.size() < 2 * cells) s.found.resize(2 * cells);
    const uint16_t* all = s.scoreAt(0);
    size_t found = k.cellsAtGate(s.found.data(), all, static_cast<size_t>(gw), scan, scans, thr, l == 0);
    if (l == 0 && found) {
      simd::PeakGrid pg;
      pg.score = all;
      pg.mark = dense ? nullptr : s.markAt(0);
      pg.gen = s.gen;
      pg.stride = static_cast<size_t>(gw);
      pg.x_max = g.gx_max;
      pg.y_max = g.gy_max;
      found = k.keepPeaks(pg, s.found.data(), found);
    }
    for (size_t i = 0; i < found; ++i) {
      const int x = s.found[2 * i], y = s.found[2 * i + 1];
      s.cells.emplace_back(cv::Point(x * T, y * T), all[static_cast<size_t>(y) * gw + x]);
    }
  }
  return !s.cells.empty();
}

// The best candidates of a template get a pixel-accurate position and the final score.
void refine(const Template& tpl, const LevelView& t0, const LevelMaps& lev0, float threshold,
            const ScoreCalibration* calibration, std::vector<std::pair<cv::Point, int>>& cells, const simd::Kernels& k,
            Scratch& s) {
  if (cells.size() > kMaxCandidatesPerTemplate) {
    std::nth_element(cells.begin(), cells.begin() + kMaxCandidatesPerTemplate, cells.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    cells.resize(kMaxCandidatesPerTemplate);
  }
  windowOffsets(t0, lev0, s.offsets, s.labels);
  const int raw_threshold = rawThreshold(threshold, t0.features.size());
  for (const auto& cell : cells) {
    const cv::Point c = cell.first;
    int bx = c.x, by = c.y;
    // The finest grid is T apart, so the best pixel is within T/2 of a grid position.
    const int raw = scoreWindow(t0, lev0, s.offsets, s.labels, c.x, c.y, std::max(1, lev0.T / 2), raw_threshold, k,
                                s, bx, by);
    if (raw < raw_threshold) continue;
    Match m;
    m.x = bx;
    m.y = by;
    m.score = percentOf(raw, t0.features.size());
    if (calibration) m.score = calibration->apply(m.score);
    m.template_id = tpl.id;
    m.object_id = tpl.object_id;
    m.box = cv::Rect(bx + tpl.box.x, by + tpl.box.y, tpl.box.width, tpl.box.height);
    s.out.push_back(m);
  }
}

// Template features lie in the matcher's packed block in the order templates are visited, but are
// mostly out of cache by the time their template comes round (a model holds megabytes of them):
// fetch the next template's early.
void prefetchFeatures(const LevelView& tl) {
  const char* p = reinterpret_cast<const char*>(tl.features.data());
  const char* end = p + tl.features.size() * sizeof(Feature);
  for (; p < end; p += 64) __builtin_prefetch(p);
}

// Best score first, then template id, row and column: a deterministic order whatever the
// threads did. Sorted as packed integer keys (scores are non-negative, so their bits order like
// them), which moves a third of the bytes of the matches and compares without branches on floats.
struct SortKey {
  uint64_t hi, lo;
  uint32_t index;
};
// `all` sorted into `sorted` (its first `limit`; 0 = all). The buffers of `keys` and `all` are the
// caller's to keep: a frame's matches run to megabytes, and fresh ones cost a page fault per 4 kB.
void sortMatches(const std::vector<Match>& all, size_t limit, std::vector<SortKey>& keys, std::vector<Match>& sorted) {
  keys.resize(all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    const Match& m = all[i];
    uint32_t bits;
    std::memcpy(&bits, &m.score, sizeof bits);
    keys[i] = {(static_cast<uint64_t>(~bits) << 32) | static_cast<uint32_t>(m.template_id),
               (static_cast<uint64_t>(static_cast<uint32_t>(m.y)) << 32) | static_cast<uint32_t>(m.x),
               static_cast<uint32_t>(i)};
  }
  const size_t n = limit > 0 ? std::min(limit, keys.size()) : keys.size();
  auto before = [](const SortKey& a, const SortKey& b) { return a.hi != b.hi ? a.hi < b.hi : a.lo < b.lo; };
  if (n < keys.size()) std::partial_sort(keys.begin(), keys.begin() + n, keys.end(), before);
  else std::sort(keys.begin(), keys.end(), before);
  sorted.clear();
  sorted.reserve(n);
  for (size_t i = 0; i < n; ++i) sorted.push_back(all[keys[i].index]);
}

// A template to match and its levels in the packed block (same count as the pyramid's).
struct Item {
  const Template* tpl;
  const LevelView* levels;
  // Its plain-score threshold and coarse gate (the options' own unless calibrated), and its
  // calibration (null = none).
  float threshold = 0, coarse = 0;
  const ScoreCalibration* calibration = nullptr;
  // anchorCells() of the template: here, as cascades read it for every member each frame and
  // the Template itself is far out of cache by then.
  cv::Point anchor;
};

// A task's templates: a run of the call's items.
struct Items {
  const Item* p = nullptr;
  size_t n = 0;
  size_t size() const { return n; }
  const Item& operator[](size_t i) const { return p[i]; }
  const Item* begin() const { return p; }
  const Item* end() const { return p + n; }
};

// Below the coarsest level: `s.cells` holds the template's coarsest-level candidates.
void finishTemplate(const Item& t, const FeaturePyramid& pyr, const MatchOptions& opt, const simd::Kernels& k,
                    Scratch& s) {
  const int top = static_cast<int>(pyr.levels.size()) - 1;
  bool any = !s.cells.empty();
  for (int l = top - 1; any && l >= 0; --l)
    any = levelPass(t.levels, pyr, l, t.threshold, t.coarse, opt.grid_margin, k, s);
  if (!any) return;
  if (opt.color_check > 0 && !t.tpl->colors.empty())  // cheap, and it spares most pixel searches on clutter
    s.cells.erase(std::remove_if(s.cells.begin(), s.cells.end(),
                                 [&](const auto& c) {
                                   return colorAgreement(*t.tpl, pyr.color_map, c.first.x, c.first.y) < opt.color_check;
                                 }),
                  s.cells.end());
  if (!s.cells.empty()) refine(*t.tpl, t.levels[0], pyr.levels[0], t.threshold, t.calibration, s.cells, k, s);
}

// Whether a coarsest-level candidate of `tpl` at `cell` (that level's pixels) may end in one of
// the regions: its level-0 box, grown by what the finer levels may still move it, meets one.
bool mayReachRegion(const Template& tpl, cv::Point cell, const FeaturePyramid& pyr, const MatchOptions& opt) {
  if (opt.regions.empty()) return true;
  const int top = static_cast<int>(pyr.levels.size()) - 1;
  const int scale = 1 << top;
  const int tol = (pyr.levels[top].T + 1) * scale;
  const cv::Rect2d grown(cell.x * scale + tpl.box.x - tol, cell.y * scale + tpl.box.y - tol, tpl.box.width + 2.0 * tol,
                         tpl.box.height + 2.0 * tol);
  for (const cv::Rect2d& r : opt.regions)
    if ((grown & r).area() > 0) return true;
  return false;
}

// Rows of the coarsest grid to score (clipped to the grid; the default is all of them).
struct RowRange {
  int y0 = 0, y1 = INT_MAX;
};

// Every template of the group. `keep(i, cell)` drops template i's coarsest-level candidates
// outside a cascade's surviving windows, and `rows(i)` spares it the rows where it keeps none.
template <typename Keep, typename Rows>
void matchGroup(const Items& group, const FeaturePyramid& pyr, const MatchOptions& opt,
                const simd::Kernels& k, Scratch& s, Keep keep, Rows rows) {
  const int top = static_cast<int>(pyr.levels.size()) - 1;
  // The coarsest level of the whole group first: its memories then stay in cache from template to
  // template instead of being evicted by the finer levels' windows in between.
  s.coarse.clear();
  s.coarse_end.clear();
  for (size_t i = 0; i < group.size(); ++i) {
    const Item& t = group[i];
    if (i + 1 < group.size()) prefetchFeatures(group[i + 1].levels[top]);
    s.cells.clear();
    const RowRange r = rows(i);
    levelPass(t.levels, pyr, top, t.threshold, t.coarse, opt.grid_margin, k, s, r.y0, r.y1);
    for (const auto& c : s.cells)
      if (keep(i, c.first) && mayReachRegion(*t.tpl, c.first, pyr, opt)) s.coarse.push_back(c);
    s.coarse_end.push_back(s.coarse.size());
  }
  if (opt.coarse_only) {  // the coarsest level's candidates themselves, at their coarse scores
    size_t b = 0;
    for (size_t i = 0; i < group.size(); ++i) {
      const Template& tpl = *group[i].tpl;
      const size_t n = group[i].levels[top].features.size();
      for (size_t c = b; c < s.coarse_end[i]; ++c) {
        Match m;
        m.x = s.coarse[c].first.x << top;
        m.y = s.coarse[c].first.y << top;
        m.score = percentOf(s.coarse[c].second, n);
        m.template_id = tpl.id;
        m.object_id = tpl.object_id;
        m.box = cv::Rect(m.x + tpl.box.x, m.y + tpl.box.y, tpl.box.width, tpl.box.height);
        s.out.push_back(m);
      }
      b = s.coarse_end[i];
    }
    return;
  }
  size_t begin = 0;
  for (size_t i = 0; i < group.size(); ++i) {
    s.cells.assign(s.coarse.begin() + begin, s.coarse.begin() + s.coarse_end[i]);
    begin = s.coarse_end[i];
    // The next template that goes on below the coarsest level: its finer features.
    for (size_t j = i + 1; !s.cells.empty() && j < group.size(); ++j)
      if (s.coarse_end[j] > s.coarse_end[j - 1]) {
        for (int l = top - 1; l >= 0; --l) prefetchFeatures(group[j].levels[l]);
        break;
      }
    finishTemplate(group[i], pyr, opt, k, s);
  }
}

// How far around a cascade's surviving window a member's coarsest-level candidates are kept: the
// anchors are rounded to whole cells, and the cascade was trained on windows up to a cell off.
constexpr int kSeedRadius = 1;

// A cascade on the coarsest level: windows are the cells where the object's anchor may lie, so
// that every member's origin cell (window - anchorCells) is covered. Stage by stage, a window
// whose template scores at least tau gains alpha; below the stage's rejection threshold it is
// dropped. The members go on only from their candidates near a window that reached the end, and
// not at all when none did. The coarsest grid is small (300 cells for VGA at 5,8,8): scoring it
// whole is cheaper than scoring scattered cells, so stages and members score it densely.
void runCascade(const Cascade& c, const Items& members, const PackedTemplates& p,
                const FeaturePyramid& pyr, const MatchOptions& opt, const simd::Kernels& k, Scratch& s) {
  const int top = static_cast<int>(pyr.levels.size()) - 1;
  const LevelMaps& lev = pyr.levels[top];
  const int gw = lev.grid_w;
  int x0 = INT32_MAX, y0 = INT32_MAX, x1 = INT32_MIN, y1 = INT32_MIN;
  for (const Item& it : members) {
    const Grid g = gridOf(it.levels[top], lev);
    if (!g.fits()) continue;
    const cv::Point d = it.anchor;
    x0 = std::min(x0, d.x);
    y0 = std::min(y0, d.y);
    x1 = std::max(x1, g.gx_max + d.x);
    y1 = std::max(y1, g.gy_max + d.y);
  }
  if (x0 > x1 || y0 > y1) return;
  s.alive.clear();
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) s.alive.emplace_back(x, y);
  s.partial.assign(s.alive.size(), 0.0f);
  MatchTimings& n = s.counts;
  n.windows += s.alive.size();
  if (n.stage_in.size() < c.stages.size()) {
    n.stage_in.resize(c.stages.size(), 0);
    n.stage_rejected.resize(c.stages.size(), 0);
  }
  for (size_t si = 0; si < c.stages.size() && !s.alive.empty(); ++si) {
    const CascadeStage& st = c.stages[si];
    const LevelView& tl = p.views[p.first_view[st.template_id] + top];
    const cv::Point d = p.anchor_cells[st.template_id];
    const Grid g = gridOf(tl, lev);
    n.stage_in[si] += s.alive.size();
    const int thr = std::max(0, rawThreshold(st.tau, tl.features.size()));
    if (g.fits()) {
      newMarks(s, static_cast<size_t>(gw) * lev.grid_h);
      s.setSpans({Span{0, 0, (g.gy_max + 1) * gw - 1}});
      scoreSpans(tl, lev, k, s, static_cast<uint16_t>(std::min(thr, 65535)));  // only "at least tau" counts
    }
    size_t kept = 0;
    for (size_t i = 0; i < s.alive.size(); ++i) {
      const cv::Point w = s.alive[i];
      const int ox = w.x - d.x, oy = w.y - d.y;
      float f = s.partial[i];
      if (g.fits() && ox >= 0 && oy >= 0 && ox <= g.gx_max && oy <= g.gy_max &&
          *s.scoreAt(static_cast<size_t>(oy) * gw + ox) >= thr)
        f += st.alpha;
      if (f < st.reject) continue;
      s.alive[kept] = w;
      s.partial[kept++] = f;
    }
    n.stage_rejected[si] += s.alive.size() - kept;
    s.alive.resize(kept);
    s.partial.resize(kept);
  }
  n.windows_passed += s.alive.size();
  if (s.alive.empty()) return;
  // The windows within kSeedRadius of a passing one, as a bitmap over the window range, and the
  // rows it has any in.
  const int ww = x1 - x0 + 1, wh = y1 - y0 + 1;
  const size_t windows = static_cast<size_t>(ww) * wh;
  std::vector<uint8_t>& near = s.near_survivor;
  near.assign(windows, 0);
  int ny0 = wh, ny1 = -1;
  for (const cv::Point& w : s.alive)
    for (int y = std::max(y0, w.y - kSeedRadius); y <= std::min(y1, w.y + kSeedRadius); ++y) {
      for (int x = std::max(x0, w.x - kSeedRadius); x <= std::min(x1, w.x + kSeedRadius); ++x)
        near[static_cast<size_t>(y - y0) * ww + (x - x0)] = 1;
      ny0 = std::min(ny0, y - y0);
      ny1 = std::max(ny1, y - y0);
    }
  const int T = lev.T;
  // A member's coarsest-level candidate at `cell` (that level's pixels): its window's index, or
  // -1 where that window is not near a passing one.
  auto windowOf = [&](const cv::Point& d, cv::Point cell) -> long {
    const int wx = cell.x / T + d.x - x0, wy = cell.y / T + d.y - y0;
    if (wx < 0 || wy < 0 || wx >= ww || wy >= wh) return -1;
    const size_t w = static_cast<size_t>(wy) * ww + wx;
    return near[w] ? static_cast<long>(w) : -1;
  };
  // A member's origin row is its window's less its anchor's: only the rows of windows near a
  // passing one need scoring. (A one-level pyramid's level 0 is scored whole: its peaks compare
  // every neighbour.)
  auto memberRows = [&](size_t i) {
    return top > 0 ? RowRange{y0 + ny0 - members[i].anchor.y, y0 + ny1 - members[i].anchor.y} : RowRange{};
  };
  if (opt.cascade_best <= 0 || opt.coarse_only) {
    matchGroup(members, pyr, opt, k, s,
               [&](size_t i, cv::Point cell) { return windowOf(members[i].anchor, cell) >= 0; }, memberRows);
    return;
  }
  // The members' coarsest-level candidates near passing windows, by the window of their anchor;
  // per window the best `cascade_best` (by their margin over their coarse gate) go on.
  const size_t K = static_cast<size_t>(opt.cascade_best);
  std::vector<WindowCandidate>& best = s.window_candidates;  // K a window, best first
  std::vector<uint8_t>& held = s.window_held;
  best.resize(windows * K);
  held.assign(windows, 0);
  for (size_t i = 0; i < members.size(); ++i) {
    const Item& t = members[i];
    if (i + 1 < members.size()) prefetchFeatures(members[i + 1].levels[top]);
    const cv::Point d = t.anchor;
    s.cells.clear();
    const RowRange r = memberRows(i);
    levelPass(t.levels, pyr, top, t.threshold, t.coarse, opt.grid_margin, k, s, r.y0, r.y1);
    const size_t n = t.levels[top].features.size();
    for (const auto& c : s.cells) {
      const long w = windowOf(d, c.first);
      if (w < 0 || !mayReachRegion(*t.tpl, c.first, pyr, opt)) continue;
      const WindowCandidate wc{percentOf(c.second, n) - t.coarse, static_cast<uint32_t>(i), c.first, c.second};
      WindowCandidate* list = &best[static_cast<size_t>(w) * K];
      size_t j = held[w];
      if (j == K) {  // full: replaces the last if better (an earlier member wins a tie)
        if (!(wc.margin > list[K - 1].margin)) continue;
        --j;
      } else {
        ++held[w];
      }
      for (; j > 0 && wc.margin > list[j - 1].margin; --j) list[j] = list[j - 1];
      list[j] = wc;
    }
  }
  // The kept candidates member by member (a counting sort), each member's finer levels once.
  std::vector<size_t>& start = s.member_start;
  start.assign(members.size() + 1, 0);
  for (size_t w = 0; w < windows; ++w)
    for (size_t j = 0; j < held[w]; ++j) ++start[best[w * K + j].member + 1];
  for (size_t i = 0; i < members.size(); ++i) start[i + 1] += start[i];
  std::vector<std::pair<cv::Point, int>>& by_member = s.by_member;
  by_member.resize(start.back());
  {
    std::vector<size_t>& fill = s.member_fill;
    fill.assign(start.begin(), start.end() - 1);
    for (size_t w = 0; w < windows; ++w)
      for (size_t j = 0; j < held[w]; ++j) {
        const WindowCandidate& c = best[w * K + j];
        by_member[fill[c.member]++] = {c.cell, c.raw};
      }
  }
  for (size_t i = 0; i < members.size(); ++i) {
    if (start[i] == start[i + 1]) continue;
    s.cells.assign(by_member.begin() + static_cast<std::ptrdiff_t>(start[i]),
                   by_member.begin() + static_cast<std::ptrdiff_t>(start[i + 1]));
    finishTemplate(members[i], pyr, opt, k, s);
  }
}

}  // namespace

bool inRegion(const cv::Rect& box, const cv::Rect2d& region) {
  const double shared = (cv::Rect2d(box) & region).area();
  const double smaller = std::min(static_cast<double>(box.area()), region.area());
  return smaller > 0 && shared >= 0.5 * smaller;
}

Matcher::Matcher(std::shared_ptr<const Model> model) : model_(std::move(model)) {
  if (!model_) throw std::invalid_argument("no model");
  if (const std::string e = validateCascades(*model_); !e.empty()) throw std::invalid_argument("model: " + e);
  if (const std::string e = validateCalibration(*model_); !e.empty()) throw std::invalid_argument("model: " + e);
  packed_ = std::make_shared<const PackedTemplates>(*model_);
  extents_ = std::make_shared<const SearchExtents>(searchExtents(*model_));
}

float Matcher::scoreAt(const TemplateLevel& t, const LevelMaps& level, int x, int y) {
  if (x < 0 || y < 0 || x + t.width > level.size.width || y + t.height > level.size.height) return -1;
  int sum = 0;
  if (!level.response[0].empty()) {
    for (const Feature& f : t.features) sum += level.response[f.label].at<uint8_t>(y + f.y, x + f.x);
  } else {  // a pyramid's level: its spread bitmask
    for (const Feature& f : t.features) sum += simd::responseOf(f.label, level.spread.at<uint8_t>(y + f.y, x + f.x));
  }
  return percentOf(sum, t.features.size());
}

std::vector<Match> Matcher::match(const FeaturePyramid& pyr, const MatchOptions& options,
                                  MatchTimings* timings) const {
  // A pyramid of part of the frame: the regions in its pixels, the matches back in the frame's.
  MatchOptions opt = options;
  for (cv::Rect2d& r : opt.regions) r -= cv::Point2d(pyr.origin);
  const auto t0 = std::chrono::steady_clock::now();
  const Model& m = *model_;
  if (!pyr.params.sameMaps(m.params) || pyr.levels.size() != m.params.T.size())
    throw std::invalid_argument("the feature pyramid was built with other parameters than the model's");
  if (!(opt.threshold >= 0 && opt.threshold <= 100)) throw std::invalid_argument("threshold must be 0..100");
  if (!(opt.coarse_threshold <= 100))  // NaN fails too
    throw std::invalid_argument("coarse threshold must be 0..100, or negative for automatic");
  if (!(opt.grid_margin >= 0 && opt.grid_margin <= 100)) throw std::invalid_argument("grid margin must be 0..100");
  if (!(opt.color_check >= 0 && opt.color_check <= 1)) throw std::invalid_argument("colour check must be 0..1");
  if (opt.cascade_best < 0 || opt.cascade_best > kMaxCascadeBest)
    throw std::invalid_argument("cascade best must be 0..64");
  if (opt.color_check > 0 && (pyr.color_map.type() != CV_8U || pyr.color_map.size() != pyr.size()))
    throw std::invalid_argument("the colour check needs a pyramid built with its colour map from a colour frame");

  if (opt.search == SearchMode::FirstMatch) return firstMatch(pyr, options, timings, t0);

  const PackedTemplates& p = *packed_;
  auto wanted = [&](size_t i) {
    return p.level_count[i] == static_cast<int>(pyr.levels.size()) &&
           (opt.objects.empty() || std::find(opt.objects.begin(), opt.objects.end(), p.object_id[i]) != opt.objects.end());
  };
  const bool cascades = opt.method == MatchMethod::Auto && !m.cascades.empty();
  const bool calibrated = opt.calibrated && !m.calibration.empty();
  auto item = [&](size_t i) {
    Item it{&m.templates[i], &p.views[p.first_view[i]], opt.threshold, opt.coarseGate(), nullptr, p.anchor_cells[i]};
    if (calibrated) {
      it.calibration = &m.calibration[i];
      it.threshold = std::min(100.0f, std::max(0.0f, it.calibration->invert(opt.threshold)));
      it.coarse = opt.coarse_threshold < 0 ? 50.0f + it.threshold / 2 : opt.coarse_threshold;
    }
    return it;
  };
  // Tasks: first the cascades (the larger ones), then groups of the other templates, each a run
  // of one list of items. The lists are the thread's, kept from call to call: a model of many
  // templates would otherwise allocate (and fault in) megabytes of them every frame.
  struct Task {
    const Cascade* cascade;
    size_t begin, end;  // in `items`
  };
  // Named through references: in the workers' lambdas below, the thread_locals themselves would
  // be each worker's own.
  thread_local std::vector<Item> call_items;
  thread_local std::vector<Task> call_tasks;
  std::vector<Item>& items = call_items;
  std::vector<Task>& tasks = call_tasks;
  items.clear();
  tasks.clear();
  if (cascades)
    for (const Cascade& c : m.cascades) {
      const size_t begin = items.size();
      for (int id : c.members)
        if (wanted(static_cast<size_t>(id))) items.push_back(item(static_cast<size_t>(id)));
      if (items.size() > begin) tasks.push_back({&c, begin, items.size()});
    }
  const size_t plain = items.size();
  for (size_t i = 0; i < m.templates.size(); ++i)
    if (wanted(i) && !(cascades && p.in_cascade[i])) items.push_back(item(i));
  for (size_t g = plain; g < items.size(); g += kGroupSize)
    tasks.push_back({nullptr, g, std::min(items.size(), g + kGroupSize)});

  const simd::Kernels& k = simd::kernels();
  // Scratch buffers live per thread across calls: fresh ones every frame cost page faults.
  thread_local Scratch scratch;
  thread_local std::vector<Match> merged;  // the threads' matches, unsorted
  thread_local std::vector<SortKey> keys;
  auto runTask = [&](const Task& t, Scratch& s) {
    const Items run{items.data() + t.begin, t.end - t.begin};
    if (t.cascade) runCascade(*t.cascade, run, p, pyr, opt, k, s);
    else matchGroup(run, pyr, opt, k, s, [](size_t, cv::Point) { return true; }, [](size_t) { return RowRange{}; });
  };
  auto reset = [](Scratch& s) {
    s.out.clear();
    s.counts = MatchTimings();
  };
  MatchTimings counts;
  std::vector<Match>* found = &scratch.out;
  if (opt.threads <= 1) {
    reset(scratch);
    for (const Task& t : tasks) runTask(t, scratch);
    counts.addCounts(scratch.counts);
  } else {
    // Copied out of the worker's scratch at once: once the task ends, the worker may run another
    // call's tasks on it.
    struct Found {
      std::vector<Match> matches;
      MatchTimings counts;
    };
    tbb::enumerable_thread_specific<Found> per_thread;
    tbb::task_arena arena(opt.threads);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, tasks.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
        Scratch& s = scratch;
        reset(s);
        for (size_t ti = r.begin(); ti != r.end(); ++ti) runTask(tasks[ti], s);
        Found& mine = per_thread.local();
        mine.matches.insert(mine.matches.end(), s.out.begin(), s.out.end());
        mine.counts.addCounts(s.counts);
      });
    });
    merged.clear();
    for (const Found& v : per_thread) {
      merged.insert(merged.end(), v.matches.begin(), v.matches.end());
      counts.addCounts(v.counts);
    }
    found = &merged;
  }
  if (!options.regions.empty())  // in the frame's coordinates: shifting fractional regions could round
    found->erase(std::remove_if(found->begin(), found->end(),
                                [&](const Match& mt) {
                                  return std::none_of(options.regions.begin(), options.regions.end(),
                                                      [&](const cv::Rect2d& r) { return inRegion(mt.box + pyr.origin, r); });
                                }),
                 found->end());
  std::vector<Match> all;
  sortMatches(*found, opt.max_detections > 0 ? static_cast<size_t>(opt.max_detections) : 0, keys, all);
  for (Match& m : all) {
    m.x += pyr.origin.x;
    m.y += pyr.origin.y;
    m.box += pyr.origin;
    placeMatch(*model_, m);  // rotated boxes and placements (dtt/shape.hpp)
  }
  if (timings) {
    *timings = counts;
    timings->objects_tried = static_cast<int>(opt.objects.empty() ? m.objects.size() : opt.objects.size());
    timings->matching_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  return all;
}

std::vector<Match> Matcher::firstMatch(const FeaturePyramid& pyr, const MatchOptions& opt, MatchTimings* timings,
                                       std::chrono::steady_clock::time_point t0) const {
  std::vector<int> order = opt.objects;
  if (order.empty())
    for (int i = 0; i < static_cast<int>(model_->objects.size()); ++i) order.push_back(i);
  MatchOptions one = opt;
  one.search = SearchMode::All;
  MatchTimings total, t;
  std::vector<Match> found;
  for (int id : order) {
    one.objects = {id};
    found = match(pyr, one, &t);
    total.addCounts(t);
    if (!found.empty()) break;  // the first object with a match above the threshold
  }
  if (timings) {
    *timings = total;
    timings->matching_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  return found;
}

std::vector<Match> Matcher::detect(const cv::Mat& image, const MatchOptions& options) const {
  auto pyr = buildPyramid(image, model_->params, nullptr, options.color_check > 0);
  return match(*pyr, options);
}

}  // namespace dtt
