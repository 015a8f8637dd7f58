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
  const int n = static_cast<int>(model.templates.size());
  auto footprint = [&](const Template& t) {  // level-0 pixels: every level must fit
    cv::Size f;
    for (size_t l = 0; l < t.levels.size(); ++l) {
      f.width = std::max(f.width, (t.levels[l].width + 1) << l);
      f.height = std::max(f.height, (t.levels[l].height + 1) << l);
    }
    return f;
  };
  // Cascades: at a member's window, stage template j is scored at the member's origin moved by
  // the difference of their anchor cells, and seeds are taken a window around survivors, so
  // stage j's footprint reaches (d_j - d_i) cells + 1 to the left and (d_i - d_j) cells + 1 +
  // its extra width to the right of member i's.
  const int cell = (1 << (L - 1)) * p.T[L - 1];
  std::vector<cv::Vec4f> reach(n, cv::Vec4f(0, 0, 0, 0));
  for (const Cascade& c : model.cascades)
    for (int i : c.members) {
      if (i < 0 || i >= n) continue;
      const cv::Point di = anchorCells(model.templates[i], p);
      const cv::Size fi = footprint(model.templates[i]);
      for (const CascadeStage& st : c.stages) {
        if (st.template_id < 0 || st.template_id >= n) continue;
        const Template& tj = model.templates[st.template_id];
        const cv::Point dj = anchorCells(tj, p);
        const cv::Size fj = footprint(tj);
        cv::Vec4f& r = reach[i];
        r[0] = std::max(r[0], static_cast<float>((dj.x - di.x + 1) * cell));
        r[1] = std::max(r[1], static_cast<float>((dj.y - di.y + 1) * cell));
        r[2] = std::max(r[2], static_cast<float>((di.x - dj.x + 1) * cell + fj.width - fi.width));
        r[3] = std::max(r[3], static_cast<float>((di.y - dj.y + 1) * cell + fj.height - fi.height));
      }
    }
  std::vector<std::vector<SearchExtents::Box>> per_object(objects);
  for (const Template& t : model.templates) {
    if (static_cast<int>(t.levels.size()) != L || t.object_id < 0 || t.object_id >= objects)
      continue;  // never matched on this pyramid
    const cv::Size f = footprint(t);
    const cv::Vec4f& r = reach[t.id >= 0 && t.id < n ? t.id : 0];
    per_object[t.object_id].push_back({static_cast<float>(t.box.x), static_cast<float>(t.box.y),
                                       static_cast<float>(t.box.width), static_cast<float>(t.box.height),
                                       static_cast<float>(f.width), static_cast<float>(f.height), r[0], r[1], r[2],
                                       r[3]});
  }
  for (const auto& boxes : per_object) {
    e.object_begin.push_back(e.boxes.size());
    e.boxes.insert(e.boxes.end(), boxes.begin(), boxes.end());
  }
  e.object_begin.push_back(e.boxes.size());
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
  const float cascades = method == MatchMethod::Auto ? 1.0f : 0.0f;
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
        x0 = std::min(x0, lx - cascades * b.cl), y0 = std::min(y0, ly - cascades * b.ct);
        x1 = std::max(x1, hx + b.fw + cascades * b.cr), y1 = std::max(y1, hy + b.fh + cascades * b.cb);
      }
    }
  }
  if (!(x0 <= x1 && y0 <= y1)) return whole;  // no template can lie in a region: nothing to save
  const int grow = e.border + e.drift + 2;  // + rounding of the float bounds
  // Clamped in double first: a region far outside the frame must not overflow an int.
  auto clamp = [](double v, int hi) { return static_cast<int>(std::min<double>(hi, std::max(0.0, v))); };
  const int ax = clamp(std::floor(x0) - grow, frame.width), ay = clamp(std::floor(y0) - grow, frame.height);
  const cv::Point tl(ax - ax % e.align, ay - ay % e.align);
  const cv::Point br(clamp(std::ceil(x1) + grow, frame.width), clamp(std::ceil(y1) + grow, frame.height));
  const cv::Rect area = cv::Rect(tl, br) & whole;
  return area.empty() ? whole : area;
}

cv::Rect searchArea(const Model& model, cv::Size frame, const std::vector<cv::Rect2d>& regions, MatchMethod method,
                    const std::vector<int>& objects) {
  return searchArea(searchExtents(model), frame, regions, method, objects);
}

}  // namespace dtt
