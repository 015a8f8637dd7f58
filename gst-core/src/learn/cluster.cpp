#include "dtt/learn/cluster.hpp"

#include "dtt/simd.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dtt::learn {
namespace {

// A template level's features spread over T as a bitmask image, with `pad` pixels of border.
struct SpreadImage {
  cv::Mat mask;
  cv::Point2f anchor;  // in mask pixels
};

SpreadImage spreadImage(const TemplateLevel& l, cv::Point2f anchor, int T, int pad) {
  SpreadImage s;
  s.mask = cv::Mat::zeros(l.height + 2 * pad + 1, l.width + 2 * pad + 1, CV_8U);
  const int r = T / 2;
  for (const Feature& f : l.features) {
    const int x0 = f.x + pad, y0 = f.y + pad;
    for (int y = std::max(0, y0 - r); y <= std::min(s.mask.rows - 1, y0 + r); ++y)
      for (int x = std::max(0, x0 - r); x <= std::min(s.mask.cols - 1, x0 + r); ++x)
        s.mask.at<uint8_t>(y, x) |= static_cast<uint8_t>(1u << f.label);
  }
  s.anchor = anchor + cv::Point2f(static_cast<float>(pad), static_cast<float>(pad));
  return s;
}

// Score (raw) of `a`'s features on `b`'s spread image with the anchors aligned, best shift.
int oneWay(const TemplateLevel& a, cv::Point2f a_anchor, const SpreadImage& b, int shift) {
  const int ox = static_cast<int>(std::lround(b.anchor.x - a_anchor.x));
  const int oy = static_cast<int>(std::lround(b.anchor.y - a_anchor.y));
  int best = 0;
  for (int dy = -shift; dy <= shift; ++dy)
    for (int dx = -shift; dx <= shift; ++dx) {
      int sum = 0;
      for (const Feature& f : a.features) {
        const int x = f.x + ox + dx, y = f.y + oy + dy;
        if (x >= 0 && y >= 0 && x < b.mask.cols && y < b.mask.rows)
          sum += simd::responseOf(f.label, b.mask.at<uint8_t>(y, x));
      }
      best = std::max(best, sum);
    }
  return best;
}

float percent(int raw, size_t n) { return n ? 100.0f * raw / (kMaxResponse * static_cast<float>(n)) : 0.0f; }

}  // namespace

float templateLevelSimilarity(const TemplateLevel& a, cv::Point2f a_anchor, const TemplateLevel& b,
                              cv::Point2f b_anchor, int T, int shift) {
  const int pad = T + shift + 1;
  const SpreadImage sa = spreadImage(a, a_anchor, T, pad), sb = spreadImage(b, b_anchor, T, pad);
  return 0.5f * (percent(oneWay(a, a_anchor, sb, shift), a.features.size()) +
                 percent(oneWay(b, b_anchor, sa, shift), b.features.size()));
}

namespace {

// The level the similarity is taken on, checked, and every template's spread image there.
struct SpreadSet {
  int level = 0;
  float scale = 1;  // level-0 pixels to that level's
  std::vector<SpreadImage> spread;
};

// The level the options name, after checking it and that every template of `ids` has it.
int checkedLevel(const Model& m, const std::vector<int>& ids, const ClusterOptions& o) {
  const int level = o.level < 0 ? m.params.levels() - 1 : o.level;
  if (level >= m.params.levels()) throw std::invalid_argument("clustering: no such pyramid level");
  for (int id : ids)
    if (id < 0 || id >= static_cast<int>(m.templates.size()) ||
        m.templates[id].levels.size() <= static_cast<size_t>(level))
      throw std::invalid_argument("clustering: template " + std::to_string(id) + " missing or without that level");
  return level;
}

SpreadSet spreadSet(const Model& m, const std::vector<int>& ids, const ClusterOptions& o) {
  SpreadSet set;
  set.level = checkedLevel(m, ids, o);
  const int T = m.params.T[set.level];
  set.scale = 1.0f / static_cast<float>(1 << set.level);
  const int pad = T + o.shift + 1;
  set.spread.resize(ids.size());
  tbb::parallel_for(size_t(0), ids.size(), [&](size_t i) {
    const Template& t = m.templates[ids[i]];
    set.spread[i] = spreadImage(t.levels[set.level], t.anchor * set.scale, T, pad);
  });
  return set;
}

}  // namespace

std::vector<std::vector<int>> clusterTemplates(const Model& m, const std::vector<int>& ids, const ClusterOptions& o) {
  if (o.clusters < 1) throw std::invalid_argument("clustering: at least one cluster");
  const SpreadSet set = spreadSet(m, ids, o);
  const int L = set.level;
  const float s = set.scale;
  const size_t n = ids.size();
  const std::vector<SpreadImage>& spread = set.spread;
  // Full similarity matrix (n^2 floats: 13 MB for 1,800 templates).
  std::vector<float> sim(n * n, 0.0f);
  tbb::parallel_for(size_t(0), n, [&](size_t i) {
    const Template& a = m.templates[ids[i]];
    for (size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      sim[i * n + j] = percent(oneWay(a.levels[L], a.anchor * s, spread[j], o.shift), a.levels[L].features.size());
    }
  });
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) sim[i * n + j] = sim[j * n + i] = 0.5f * (sim[i * n + j] + sim[j * n + i]);
  // Agglomeration with average linkage (Lance-Williams update), each row's best partner cached.
  std::vector<std::vector<int>> members(n);
  std::vector<size_t> size(n, 1);
  std::vector<char> active(n, 1);
  for (size_t i = 0; i < n; ++i) members[i] = {ids[i]};
  std::vector<size_t> best(n, n);
  auto rescan = [&](size_t i) {
    best[i] = n;
    float b = -1;
    for (size_t j = 0; j < n; ++j)
      if (j != i && active[j] && sim[i * n + j] > b) { b = sim[i * n + j]; best[i] = j; }
  };
  for (size_t i = 0; i < n; ++i) rescan(i);
  size_t count = n;
  while (count > static_cast<size_t>(o.clusters)) {
    size_t bi = n;
    float bv = -1;
    for (size_t i = 0; i < n; ++i)
      if (active[i] && best[i] < n && sim[i * n + best[i]] > bv) { bv = sim[i * n + best[i]]; bi = i; }
    if (bi == n) break;
    const size_t a = std::min(bi, best[bi]), b = std::max(bi, best[bi]);
    for (size_t j = 0; j < n; ++j) {
      if (!active[j] || j == a || j == b) continue;
      const float v = (size[a] * sim[a * n + j] + size[b] * sim[b * n + j]) / static_cast<float>(size[a] + size[b]);
      sim[a * n + j] = sim[j * n + a] = v;
    }
    size[a] += size[b];
    members[a].insert(members[a].end(), members[b].begin(), members[b].end());
    members[b].clear();
    active[b] = 0;
    --count;
    for (size_t j = 0; j < n; ++j) {
      if (!active[j]) continue;
      if (j == a || best[j] == a || best[j] == b) rescan(j);  // its best partner changed or went
      else if (best[j] < n && sim[j * n + a] > sim[j * n + best[j]]) best[j] = a;
    }
  }
  std::vector<std::vector<int>> out;
  for (size_t i = 0; i < n; ++i)
    if (active[i]) {
      std::sort(members[i].begin(), members[i].end());
      out.push_back(std::move(members[i]));
    }
  std::sort(out.begin(), out.end(), [](const auto& x, const auto& y) { return x.front() < y.front(); });
  return out;
}

std::vector<int> representativeTemplates(const Model& m, const std::vector<int>& ids, int count,
                                         const ClusterOptions& o) {
  if (count < 1) throw std::invalid_argument("representative templates: at least one");
  const size_t n = ids.size();
  if (static_cast<size_t>(count) >= n) {
    checkedLevel(m, ids, o);
    return ids;
  }
  const SpreadSet set = spreadSet(m, ids, o);
  // cover[j]: the best percent a chosen template reaches on template j (-1: none chosen yet);
  // a chosen template is out of the running, so that no template is chosen twice even when
  // every other one is covered whole (copies, symmetric views).
  std::vector<float> cover(n, -1.0f);
  std::vector<char> taken(n, 0);
  std::vector<int> chosen;
  size_t next = 0;
  while (chosen.size() < static_cast<size_t>(count)) {
    chosen.push_back(ids[next]);
    taken[next] = 1;
    const Template& a = m.templates[ids[next]];
    const TemplateLevel& al = a.levels[set.level];
    tbb::parallel_for(size_t(0), n, [&](size_t j) {
      cover[j] = std::max(cover[j], percent(oneWay(al, a.anchor * set.scale, set.spread[j], o.shift), al.features.size()));
    });
    // The worst covered of the others (ties: the first in `ids`).
    float worst = std::numeric_limits<float>::infinity();
    for (size_t j = 0; j < n; ++j)
      if (!taken[j] && cover[j] < worst) {
        worst = cover[j];
        next = j;
      }
  }
  return chosen;
}

}  // namespace dtt::learn
