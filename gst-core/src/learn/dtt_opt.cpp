#include "dtt/learn/dtt_opt.hpp"

#include "dtt/learn/mip.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/simd.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace dtt::learn {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Raw score of a template level with its origin at (x, y) of a spread bitmask; 0 where it does
// not fit (the matcher never places a template across a border).
uint16_t rawScore(const TemplateLevel& l, const cv::Mat& spread, int x, int y) {
  if (x < 0 || y < 0 || x + l.width > spread.cols || y + l.height > spread.rows) return 0;
  int sum = 0;
  for (const Feature& f : l.features) sum += simd::responseOf(f.label, spread.at<uint8_t>(y + f.y, x + f.x));
  return static_cast<uint16_t>(sum);
}

// A training window on the coarsest level: a spread image and where in it the anchor cell sits
// (in pixels); template t is placed with its origin at pos - anchorCells(t) * T.
struct Window {
  const cv::Mat* spread;
  cv::Point pos;
};

}  // namespace

PositiveView positiveFromImage(const Template& t, const cv::Mat& image, cv::Point origin0, const Params& params) {
  const int L = params.levels() - 1;
  const int margin = 2 * (1 << L) * params.T[L] + 8;
  const cv::Rect want(origin0.x - margin, origin0.y - margin, t.levels[0].width + 2 * margin,
                      t.levels[0].height + 2 * margin);
  const cv::Rect crop = want & cv::Rect(0, 0, image.cols, image.rows);
  if (crop.empty()) throw std::invalid_argument("DTT-OPT: the view does not contain its template");
  auto pyr = buildPyramid(image(crop).clone(), params);
  PositiveView v;
  v.template_id = t.id;
  v.spread = pyr->levels[L].spread.clone();
  v.anchor = (cv::Point2f(origin0 - crop.tl()) + t.anchor) * (1.0f / static_cast<float>(1 << L));
  return v;
}

PositiveView positiveFromTemplate(const Template& t, const Params& params) {
  const int L = params.levels() - 1, T = params.T[L];
  const TemplateLevel& l = t.levels[L];
  const int pad = 2 * T + 2, r = T / 2;
  PositiveView v;
  v.template_id = t.id;
  v.spread = cv::Mat::zeros(l.height + 2 * pad, l.width + 2 * pad, CV_8U);
  for (const Feature& f : l.features)
    for (int y = f.y + pad - r; y <= f.y + pad + r; ++y)
      for (int x = f.x + pad - r; x <= f.x + pad + r; ++x)
        if (x >= 0 && y >= 0 && x < v.spread.cols && y < v.spread.rows)
          v.spread.at<uint8_t>(y, x) |= static_cast<uint8_t>(1u << f.label);
  v.anchor = t.anchor * (1.0f / static_cast<float>(1 << L)) + cv::Point2f(static_cast<float>(pad), static_cast<float>(pad));
  return v;
}

std::vector<Cascade> buildCascades(const Model& m, int object_id, const std::vector<PositiveView>& positives,
                                   const NegativePool& pool, const DttOptOptions& o, CascadeStats* stats,
                                   const CascadeProgress& progress) {
  const auto t_start = Clock::now();
  if (object_id < 0 || object_id >= static_cast<int>(m.objects.size()))
    throw std::invalid_argument("DTT-OPT: unknown object id");
  const int L = m.params.levels() - 1, T = m.params.T[L];
  requirePoolFor(pool, m.params, m.params.levels(), "DTT-OPT");
  std::vector<int> ids;
  for (const Template& t : m.templates)
    if (t.object_id == object_id && t.levels.size() == static_cast<size_t>(m.params.levels()) &&
        !t.levels[L].features.empty())
      ids.push_back(t.id);
  CascadeStats st;
  st.templates = static_cast<int>(ids.size());
  if (ids.empty()) {
    if (stats) *stats = st;
    return {};
  }
  // Views per template; those without one get their own features as a view.
  std::map<int, std::vector<const PositiveView*>> views;
  for (const PositiveView& p : positives)
    if (p.template_id >= 0 && p.template_id < static_cast<int>(m.templates.size()) && !p.spread.empty())
      views[p.template_id].push_back(&p);
  std::vector<PositiveView> made;
  made.reserve(ids.size());
  for (int id : ids)
    if (!views.count(id)) made.push_back(positiveFromTemplate(m.templates[id], m.params));
  for (const PositiveView& p : made) views[p.template_id].push_back(&p);

  if (progress) progress("clustering", 0, 1);
  const auto t_cluster = Clock::now();
  const std::vector<std::vector<int>> clusters = clusterTemplates(m, ids, o.cluster);
  st.cluster_ms = msSince(t_cluster);
  if (progress) progress("clustering", 1, 1);

  const auto t_boost = Clock::now();
  const int h = T / 2;
  const cv::Point phases[5] = {{0, 0}, {-h, -h}, {-h, h}, {h, -h}, {h, h}};
  const size_t num_neg = std::min(pool.windows.size(), static_cast<size_t>(std::max(1, o.negatives)));
  std::vector<Cascade> out(clusters.size());
  std::vector<std::vector<double>> alive_after(clusters.size());
  std::vector<double> passed(clusters.size(), 0);
  std::vector<int> lost(clusters.size(), 0), npos(clusters.size(), 0);
  int done = 0;
  for (size_t ci = 0; ci < clusters.size(); ++ci) {
    const std::vector<int>& members = clusters[ci];
    cv::Point dmax(0, 0);
    for (int id : members) {
      const cv::Point d = anchorCells(m.templates[id], m.params);
      dmax.x = std::max(dmax.x, d.x);
      dmax.y = std::max(dmax.y, d.y);
    }
    // Windows: per view and phase a bag of cells around the anchor.
    std::vector<Window> positives_w;
    std::vector<std::vector<int>> bags;
    std::vector<int> centres;  // the boosting's positives: the centre window of each bag
    for (int id : members)
      for (const PositiveView* v : views[id])
        for (const cv::Point& e : phases) {
          const cv::Point c(static_cast<int>(std::lround(v->anchor.x)) - e.x, static_cast<int>(std::lround(v->anchor.y)) - e.y);
          std::vector<int> bag;
          for (int dy = -o.bag_cells; dy <= o.bag_cells; ++dy)
            for (int dx = -o.bag_cells; dx <= o.bag_cells; ++dx) {
              if (dx == 0 && dy == 0) centres.push_back(static_cast<int>(positives_w.size()));
              bag.push_back(static_cast<int>(positives_w.size()));
              positives_w.push_back({&v->spread, c + cv::Point(dx * T, dy * T)});
            }
          bags.push_back(std::move(bag));
        }
    // Negatives: the pool's windows, placed so that every member's origin lies inside the image.
    std::vector<Window> negatives_w;
    for (size_t k = 0; k < num_neg; ++k) {
      const NegativePool::Window& w = pool.windows[k];
      negatives_w.push_back({&pool.spread[L][w.image], cv::Point((w.x >> L) + dmax.x * T, (w.y >> L) + dmax.y * T)});
    }
    std::vector<int> stage_member;  // per stage, the member index
    auto scores = [&](const std::vector<Window>& ws, size_t j) {
      const Template& t = m.templates[members[j]];
      const cv::Point d = anchorCells(t, m.params) * T;
      std::vector<uint16_t> r(ws.size());
      for (size_t w = 0; w < ws.size(); ++w) r[w] = rawScore(t.levels[L], *ws[w].spread, ws[w].pos.x - d.x, ws[w].pos.y - d.y);
      return r;
    };
    Cascade& c = out[ci];
    c.object_id = object_id;
    c.members = members;
    // Boosting and MIP on the positives and `negs`; fills the cascade's stages.
    auto train = [&](const std::vector<Window>& negs) {
      std::vector<Window> windows = positives_w;
      windows.insert(windows.end(), negs.begin(), negs.end());
      std::vector<std::vector<uint16_t>> raw(members.size());
      tbb::parallel_for(size_t(0), members.size(), [&](size_t j) { raw[j] = scores(windows, j); });
      ScoreTable table;
      std::vector<int> sample = centres;
      for (size_t k = positives_w.size(); k < windows.size(); ++k) sample.push_back(static_cast<int>(k));
      for (int i : sample) table.positive.push_back(static_cast<size_t>(i) < positives_w.size());
      for (size_t j = 0; j < members.size(); ++j) {
        table.features.push_back(static_cast<int>(m.templates[members[j]].levels[L].features.size()));
        std::vector<uint16_t> r(sample.size());
        for (size_t i = 0; i < sample.size(); ++i) r[i] = raw[j][sample[i]];
        table.raw.push_back(std::move(r));
      }
      const std::vector<WeakClassifier> weak = adaBoost(table, o.boost);
      c.stages.clear();
      stage_member.clear();
      if (weak.empty()) {  // nothing tells the views from clutter: one stage that rejects nothing
        c.stages.push_back({members.front(), 0.0f, 1.0f, 0.0f});
        stage_member.push_back(0);
        return;
      }
      std::vector<std::vector<uint8_t>> fires;
      std::vector<float> alpha;
      for (const WeakClassifier& wc : weak) {
        std::vector<uint8_t> f(positives_w.size());
        for (size_t w = 0; w < f.size(); ++w) f[w] = raw[wc.candidate][w] >= wc.raw_tau;
        fires.push_back(std::move(f));
        alpha.push_back(static_cast<float>(wc.alpha));
        const float tau = 100.0f * wc.raw_tau / (kMaxResponse * static_cast<float>(table.features[wc.candidate]));
        c.stages.push_back({members[wc.candidate], tau, static_cast<float>(wc.alpha), 0.0f});
        stage_member.push_back(wc.candidate);
      }
      float theta = std::numeric_limits<float>::quiet_NaN();
      if (o.bag_acceptance < 1.0) {  // the full classifier's threshold at that share of the bags' best windows
        std::vector<float> best;
        for (const auto& b : bags) {
          float v = 0;
          for (int w : b) {
            float f = 0;
            for (size_t k = 0; k < fires.size(); ++k) f += fires[k][w] ? alpha[k] : 0.0f;
            v = std::max(v, f);
          }
          best.push_back(v);
        }
        std::sort(best.begin(), best.end());
        const size_t drop = static_cast<size_t>(std::floor((1.0 - std::max(0.0, o.bag_acceptance)) * best.size()));
        theta = best[std::min(drop, best.size() - 1)];
      }
      const std::vector<float> reject = mipThresholds(fires, alpha, bags, theta);
      // The matcher sums the same floats in the same order; the margin only guards the reading of
      // tau back as a raw threshold.
      std::vector<float> rj(reject.size());
      for (size_t s = 0; s < reject.size(); ++s) rj[s] = c.stages[s].reject = reject[s] - 1e-4f;
      lost[ci] = 0;
      for (const auto& b : bags) {
        bool any = false;
        for (int w : b) any = any || passesCascade(fires, alpha, rj, static_cast<size_t>(w));
        lost[ci] += any ? 0 : 1;
      }
    };
    // How many of `ws` are alive after each stage of the cascade.
    auto alive = [&](const std::vector<Window>& ws, std::vector<uint8_t>* passing) {
      std::vector<float> f(ws.size(), 0.0f);
      std::vector<uint8_t> on(ws.size(), 1);
      std::vector<size_t> count;
      for (size_t k = 0; k < c.stages.size(); ++k) {
        const Template& t = m.templates[c.stages[k].template_id];
        const cv::Point d = anchorCells(t, m.params) * T;
        const int thr = static_cast<int>(
            std::ceil(c.stages[k].tau * kMaxResponse * t.levels[L].features.size() / 100.0 - 1e-6));
        size_t n = 0;
        for (size_t w = 0; w < ws.size(); ++w) {
          if (!on[w]) continue;  // only the windows still alive are scored
          const int r = rawScore(t.levels[L], *ws[w].spread, ws[w].pos.x - d.x, ws[w].pos.y - d.y);
          f[w] += r >= thr ? c.stages[k].alpha : 0.0f;
          on[w] = f[w] >= c.stages[k].reject;
          n += on[w];
        }
        count.push_back(n);
      }
      if (passing) *passing = on;
      return count;
    };
    train(negatives_w);
    if (o.bootstrap) {
      // Viola-Jones bootstrapping: every grid window of the pool's images that the first cascade
      // lets through becomes a negative too, and the cluster is trained again.
      std::vector<Window> dense;
      for (size_t img = 0; img < pool.images(); ++img) {
        const cv::Mat& sp = pool.spread[L][img];
        for (int y = 0; y + T <= sp.rows; y += T)
          for (int x = 0; x + T <= sp.cols; x += T) dense.push_back({&sp, cv::Point(x, y) + dmax * T});
      }
      std::vector<uint8_t> passing;
      alive(dense, &passing);
      std::vector<Window> hard;
      for (size_t w = 0; w < dense.size(); ++w)
        if (passing[w]) hard.push_back(dense[w]);
      if (hard.size() > num_neg) {  // evenly thinned
        std::vector<Window> thin;
        for (size_t k = 0; k < num_neg; ++k) thin.push_back(hard[k * hard.size() / num_neg]);
        hard.swap(thin);
      }
      if (!hard.empty()) {
        std::vector<Window> negs = negatives_w;
        negs.insert(negs.end(), hard.begin(), hard.end());
        train(negs);
      }
    }
    const std::vector<size_t> left = alive(negatives_w, nullptr);
    for (size_t k = 0; k < left.size(); ++k) alive_after[ci].push_back(static_cast<double>(left[k]) / num_neg);
    passed[ci] = left.empty() ? 1.0 : static_cast<double>(left.back()) / num_neg;
    npos[ci] = static_cast<int>(bags.size());
    if (progress) progress("cascades", ++done, static_cast<int>(clusters.size()));
  }
  st.boost_ms = msSince(t_boost);
  st.clusters = static_cast<int>(out.size());
  for (size_t ci = 0; ci < out.size(); ++ci) {
    st.mean_stages += static_cast<double>(out[ci].stages.size()) / out.size();
    st.negatives_passed += passed[ci] / out.size();
    st.positive_bags_lost += lost[ci];
    st.positives += npos[ci];
    if (st.negatives_alive.size() < alive_after[ci].size()) st.negatives_alive.resize(alive_after[ci].size(), 0);
  }
  std::vector<int> with(st.negatives_alive.size(), 0);
  for (size_t ci = 0; ci < out.size(); ++ci)
    for (size_t k = 0; k < alive_after[ci].size(); ++k) {
      st.negatives_alive[k] += alive_after[ci][k];
      ++with[k];
    }
  for (size_t k = 0; k < with.size(); ++k) st.negatives_alive[k] /= std::max(1, with[k]);
  st.total_ms = msSince(t_start);
  if (stats) *stats = st;
  return out;
}

void setCascades(Model& m, int object_id, std::vector<Cascade> cascades) {
  m.cascades.erase(std::remove_if(m.cascades.begin(), m.cascades.end(),
                                  [&](const Cascade& c) { return c.object_id == object_id; }),
                   m.cascades.end());
  for (Cascade& c : cascades) m.cascades.push_back(std::move(c));
}

}  // namespace dtt::learn
