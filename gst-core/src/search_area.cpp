#include "dtt/cascade.hpp"
#include "dtt/matcher.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <numeric>

namespace dtt {
namespace {

// A template's reach on the axis of one region: the origins at which its box may lie in the
// region (inRegion), as [lo, hi]; false when none may. `b0`, `bw`: the box's offset from the
// origin and its length on this axis; `r0`, `rw`: the region's; `need`: the overlap's least
// length on this axis.
bool originRange(double b0, double bw, double r0, double rw, double need, double& lo, double& hi) {
  lo = r0 + need - bw - b0;
  hi = r0 + rw - need - b0;
  return lo <= hi;
}

}  // namespace

cv::Rect searchArea(const Model& model, cv::Size frame, const std::vector<cv::Rect2d>& regions, MatchMethod method) {
  const cv::Rect whole(cv::Point(), frame);
  if (regions.empty() || frame.width <= 0 || frame.height <= 0) return whole;
  const Params& p = model.params;
  const int L = p.levels();
  // What a pyramid of a part must add around the footprints for its maps to equal the whole
  // frame's there: on each level the reach of its blur, Sobel, vote and spreading, and of
  // pyrDown (a pixel or two); and how far a coarsest-level candidate may lie from the placement
  // it ends in (as mayReachRegion), since it must fit in the part too.
  int border = 0, align = 1;
  for (int l = 0; l < L; ++l) {
    border = std::max(border, (1 << l) * (p.T[l] + p.blur_ksize / 2 + 4));
    align = std::lcm(align, (1 << l) * p.T[l]);  // every level's grid keeps its phase
  }
  const int drift = (p.T[L - 1] + 1) << (L - 1);
  // Cascades score every stage's template at each window around a member's placement: the
  // other members' footprints reach as far as the anchors spread and the largest footprint.
  const bool cascades = method == MatchMethod::Auto && !model.cascades.empty();
  const int cell = (1 << (L - 1)) * p.T[L - 1];
  int cascade_reach = 0;
  if (cascades) {
    int ax0 = INT_MAX, ax1 = INT_MIN, ay0 = INT_MAX, ay1 = INT_MIN, big = 0;
    for (const Cascade& c : model.cascades)
      for (int id : c.members) {
        const Template& t = model.templates[id];
        const cv::Point a = anchorCells(t, p);
        ax0 = std::min(ax0, a.x), ax1 = std::max(ax1, a.x), ay0 = std::min(ay0, a.y), ay1 = std::max(ay1, a.y);
        for (size_t l = 0; l < t.levels.size(); ++l)
          big = std::max({big, (t.levels[l].width + 1) << l, (t.levels[l].height + 1) << l});
      }
    if (ax0 <= ax1) cascade_reach = std::max(ax1 - ax0, ay1 - ay0) * cell + big + 2 * cell;
  }
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const Template& t : model.templates) {
    if (static_cast<int>(t.levels.size()) != L) continue;  // never matched on this pyramid
    int fw = 0, fh = 0;  // the footprint in level-0 pixels: every level must fit
    for (int l = 0; l < L; ++l) {
      fw = std::max(fw, (t.levels[l].width + 1) << l);
      fh = std::max(fh, (t.levels[l].height + 1) << l);
    }
    const double bw = t.box.width, bh = t.box.height;
    for (const cv::Rect2d& r : regions) {
      // inRegion: at least half the smaller of box and region shared, so at least that much over
      // the lesser of the two heights on the x axis (and widths on the y axis).
      const double need = 0.5 * std::min(bw * bh, r.area());
      if (!(need > 0)) continue;
      double lx, hx, ly, hy;
      if (!originRange(t.box.x, bw, r.x, r.width, need / std::min(bh, r.height), lx, hx) ||
          !originRange(t.box.y, bh, r.y, r.height, need / std::min(bw, r.width), ly, hy))
        continue;
      x0 = std::min(x0, lx), y0 = std::min(y0, ly);
      x1 = std::max(x1, hx + fw), y1 = std::max(y1, hy + fh);
    }
  }
  if (!(x0 <= x1 && y0 <= y1)) return whole;  // no template can lie in a region: nothing to save
  const int grow = border + drift + cascade_reach + 1;
  const int ax = std::max(0, static_cast<int>(std::floor(x0)) - grow);
  const int ay = std::max(0, static_cast<int>(std::floor(y0)) - grow);
  const cv::Point tl(ax - ax % align, ay - ay % align);
  const cv::Point br(static_cast<int>(std::min<double>(frame.width, std::ceil(x1) + grow)),
                     static_cast<int>(std::min<double>(frame.height, std::ceil(y1) + grow)));
  const cv::Rect area = cv::Rect(tl, br) & whole;
  return area.empty() ? whole : area;
}

}  // namespace dtt
