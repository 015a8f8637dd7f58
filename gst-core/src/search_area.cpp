#include "dtt/cascade.hpp"
#include "dtt/matcher.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <numeric>

namespace dtt {

SearchExtents searchExtents(const Model& model) {
  SearchExtents e;
  const Params& p = model.params;
  const int L = p.levels();
  // What a pyramid of a part must add around the footprints for its maps to equal the whole
  // frame's there: on each level the reach of its blur, Sobel and vote (a pixel each), spreading
  // (half its window) and pyrDown (up to two pixels); one pixel less already shows in the tests'
  // maps. And how far a coarsest-level candidate may lie from the placement it ends in (as
  // mayReachRegion), since it must fit in the part too.
  e.align = 1;
  for (int l = 0; l < L; ++l) {
    e.border = std::max(e.border, (1 << l) * (p.T[l] / 2 + p.blur_ksize / 2 + 4));
    e.align = std::lcm(e.align, (1 << l) * p.T[l]);  // every level's grid keeps its phase
  }
  e.drift = (p.T[L - 1] + 1) << (L - 1);
  const int objects = static_cast<int>(model.objects.size());
  std::vector<std::vector<SearchExtents::Box>> per_object(objects);
  for (const Template& t : model.templates) {
    if (static_cast<int>(t.levels.size()) != L || t.object_id < 0 || t.object_id >= objects)
      continue;  // never matched on this pyramid
    int fw = 0, fh = 0;  // the footprint in level-0 pixels: every level must fit
    for (int l = 0; l < L; ++l) {
      fw = std::max(fw, (t.levels[l].width + 1) << l);
      fh = std::max(fh, (t.levels[l].height + 1) << l);
    }
    per_object[t.object_id].push_back({static_cast<float>(t.box.x), static_cast<float>(t.box.y),
                                       static_cast<float>(t.box.width), static_cast<float>(t.box.height),
                                       static_cast<float>(fw), static_cast<float>(fh)});
  }
  for (const auto& boxes : per_object) {
    e.object_begin.push_back(e.boxes.size());
    e.boxes.insert(e.boxes.end(), boxes.begin(), boxes.end());
  }
  e.object_begin.push_back(e.boxes.size());
  // Cascades score every stage's template at each window around a member's placement: the
  // other members' footprints reach as far as the anchors spread and the largest footprint
  // (a bound; the tests' cascades need less).
  const int cell = (1 << (L - 1)) * p.T[L - 1];
  int ax0 = INT_MAX, ax1 = INT_MIN, ay0 = INT_MAX, ay1 = INT_MIN, big = 0;
  for (const Cascade& c : model.cascades)
    for (int id : c.members) {
      if (id < 0 || id >= static_cast<int>(model.templates.size())) continue;
      const Template& t = model.templates[id];
      const cv::Point a = anchorCells(t, p);
      ax0 = std::min(ax0, a.x), ax1 = std::max(ax1, a.x), ay0 = std::min(ay0, a.y), ay1 = std::max(ay1, a.y);
      for (size_t l = 0; l < t.levels.size(); ++l)
        big = std::max({big, (t.levels[l].width + 1) << l, (t.levels[l].height + 1) << l});
    }
  if (ax0 <= ax1) e.cascade_reach = std::max(ax1 - ax0, ay1 - ay0) * cell + big + 2 * cell;
  return e;
}

cv::Rect searchArea(const SearchExtents& e, cv::Size frame, const std::vector<cv::Rect2d>& regions,
                    MatchMethod method, const std::vector<int>& objects) {
  const cv::Rect whole(cv::Point(), frame);
  if (regions.empty() || frame.width <= 0 || frame.height <= 0) return whole;
  // The boxes of the objects asked for, as spans of `boxes`.
  std::vector<std::pair<size_t, size_t>> spans;
  const int known = static_cast<int>(e.object_begin.size()) - 1;
  if (objects.empty()) spans.emplace_back(0, e.boxes.size());
  for (int id : objects)
    if (id >= 0 && id < known) spans.emplace_back(e.object_begin[id], e.object_begin[id + 1]);
  float x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const cv::Rect2d& rd : regions) {
    const float rx = static_cast<float>(rd.x), ry = static_cast<float>(rd.y);
    const float rw = static_cast<float>(rd.width), rh = static_cast<float>(rd.height), ra = rw * rh;
    if (!(rw > 0 && rh > 0)) continue;
    for (const auto& [begin, end] : spans) {
      for (size_t i = begin; i < end; ++i) {
        const SearchExtents::Box& b = e.boxes[i];
        // inRegion: at least half the smaller of box and region shared, so on the x axis at least
        // that much over the lesser of the two heights (and widths on the y axis). The origins
        // then lie in [r + need - box length - box offset, r + region length - need - box offset].
        const float need = 0.5f * std::min(b.w * b.h, ra);
        if (!(need > 0)) continue;
        const float nx = need / std::min(b.h, rh), ny = need / std::min(b.w, rw);
        const float lx = rx + nx - b.w - b.x, hx = rx + rw - nx - b.x;
        const float ly = ry + ny - b.h - b.y, hy = ry + rh - ny - b.y;
        if (lx > hx || ly > hy) continue;
        x0 = std::min(x0, lx), y0 = std::min(y0, ly);
        x1 = std::max(x1, hx + b.fw), y1 = std::max(y1, hy + b.fh);
      }
    }
  }
  if (!(x0 <= x1 && y0 <= y1)) return whole;  // no template can lie in a region: nothing to save
  const int reach = method == MatchMethod::Auto ? e.cascade_reach : 0;
  const int grow = e.border + e.drift + reach + 2;  // + rounding of the float bounds
  const int ax = std::max(0, static_cast<int>(std::floor(x0)) - grow);
  const int ay = std::max(0, static_cast<int>(std::floor(y0)) - grow);
  const cv::Point tl(ax - ax % e.align, ay - ay % e.align);
  const cv::Point br(static_cast<int>(std::min<double>(frame.width, std::ceil(x1) + grow)),
                     static_cast<int>(std::min<double>(frame.height, std::ceil(y1) + grow)));
  const cv::Rect area = cv::Rect(tl, br) & whole;
  return area.empty() ? whole : area;
}

cv::Rect searchArea(const Model& model, cv::Size frame, const std::vector<cv::Rect2d>& regions, MatchMethod method,
                    const std::vector<int>& objects) {
  return searchArea(searchExtents(model), frame, regions, method, objects);
}

}  // namespace dtt
