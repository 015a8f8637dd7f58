#include "dtt/learn/dtt_train.hpp"

#include <opencv2/imgcodecs.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <mutex>
#include <numeric>
#include <stdexcept>

namespace dtt::learn {
namespace {

double cpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Angle in degrees between two rotations (posed templates), or between in-plane angles.
double viewAngle(const Template& a, const Template& b) {
  if (a.pose.valid && b.pose.valid) {
    const cv::Matx33d d = a.pose.R.t() * b.pose.R;
    const double c = std::clamp((d(0, 0) + d(1, 1) + d(2, 2) - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c) * 180.0 / CV_PI;
  }
  const double r = std::fmod(std::fabs(a.rotation - b.rotation), 360.0);
  return std::min(r, 360.0 - r);
}

// Where the neighbour's level-l coordinates land in the template's: the object's anchors (its
// centre for image templates, its origin's projection for posed ones) aligned.
cv::Point centreOffset(const Template& t, const Template& n, int l) {
  const cv::Point2f d = (t.anchor - n.anchor) * (1.0f / static_cast<float>(1 << l));
  return {static_cast<int>(std::lround(d.x)), static_cast<int>(std::lround(d.y))};
}

}  // namespace

FeatureSvmResult dttRefineTemplate(Template& t, const std::vector<std::vector<std::vector<uint8_t>>>& positives,
                                   const NegativePool& pool, const Params& params, const DttOptions& o) {
  FeatureSvmResult level0;
  for (size_t l = 0; l < t.levels.size() && l < static_cast<size_t>(params.levels()); ++l) {
    const TemplateLevel& lev = t.levels[l];
    if (lev.features.empty()) continue;
    FeatureSvmOptions so = o.svm;
    so.level = static_cast<int>(l);
    so.keep = o.keep > 0 ? std::min<int>(o.keep, static_cast<int>(lev.features.size())) : 0;
    const bool tune = o.tune && so.keep > 0;
    const int R = so.keep;
    if (tune) so.keep = std::min<int>(R + o.tuning.r, static_cast<int>(lev.features.size()));
    bool fits_any = false;
    for (size_t w = 0; w < pool.windows.size() && !fits_any; ++w) fits_any = fits(pool, w, so.level, lev.width, lev.height);
    static const std::vector<std::vector<uint8_t>> none;
    const auto& pos = l < positives.size() ? positives[l] : none;
    if (!fits_any) {
      // Larger than every negative window: nothing to weigh against, so keep the R features that
      // survive best on the positives.
      if (so.keep <= 0 || so.keep >= static_cast<int>(lev.features.size())) continue;
      std::vector<double> mean(lev.features.size(), 0);
      for (const auto& p : pos)
        for (size_t i = 0; i < p.size() && i < mean.size(); ++i) mean[i] += p[i];
      std::vector<int> idx(lev.features.size());
      std::iota(idx.begin(), idx.end(), 0);
      std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return mean[a] > mean[b]; });
      idx.resize(static_cast<size_t>(so.keep));
      t.levels[l] = keepFeatures(lev, idx);
      continue;
    }
    FeatureSvmResult r = selectByFeatureSvm(lev, pos, pool, so);
    if (r.kept.size() < 8) continue;  // the matcher needs a few features; keep the level whole
    if (tune) {
      TemplateLevel tuned = lev;
      TuningOptions to = o.tuning;
      to.r = std::min(to.r, std::max(0, R - 8));  // never below the matcher's few features
      tuneFeatureCount(tuned, r.kept, R, pool, static_cast<int>(l), to);
      t.levels[l] = std::move(tuned);
    } else {
      t.levels[l] = keepFeatures(lev, r.kept);
    }
    if (l == 0) level0 = std::move(r);
  }
  return level0;
}

DttStats dttRefine(Model& model, int object_id, const NegativePool& pool, const DttOptions& o,
                   const DttProgress& progress) {
  if (object_id < 0 || object_id >= static_cast<int>(model.objects.size()))
    throw std::invalid_argument("DTT: unknown object id");
  requirePoolFor(pool, model.params, model.params.levels(), "DTT");
  std::vector<int> ids;
  for (const Template& t : model.templates)
    if (t.object_id == object_id) ids.push_back(t.id);
  const std::vector<Template> before = [&] {  // neighbours are judged on the unrefined templates
    std::vector<Template> v;
    for (int id : ids) v.push_back(model.templates[id]);
    return v;
  }();
  DttStats st;
  st.templates = static_cast<int>(ids.size());
  std::vector<double> cpu(ids.size(), 0), fill0(ids.size(), 0), fill1(ids.size(), 0), npos(ids.size(), 0);
  std::atomic<int> done{0};
  std::mutex progress_lock;
  const auto t0 = std::chrono::steady_clock::now();
  tbb::parallel_for(size_t(0), ids.size(), [&](size_t k) {
    const double c0 = cpuMs();
    const Template& t = before[k];
    Template& out = model.templates[ids[k]];
    std::vector<std::vector<std::vector<uint8_t>>> positives(t.levels.size());
    for (size_t l = 0; l < t.levels.size() && l < static_cast<size_t>(model.params.levels()); ++l) {
      const TemplateLevel& lev = t.levels[l];
      if (lev.features.empty()) continue;
      const int T = model.params.T[l];
      // Neighbours: nearby views whose features cover at least min_similarity of the template's.
      std::vector<std::pair<double, std::vector<uint8_t>>> near;
      for (size_t j = 0; j < before.size(); ++j) {
        const Template& n = before[j];
        if (j == k || n.levels.size() <= l || viewAngle(t, n) > o.max_view_angle) continue;
        const double ratio = std::max(t.scale, n.scale) / std::max(1e-6f, std::min(t.scale, n.scale));
        if (ratio > o.max_scale_ratio) continue;
        float sim = 0;
        std::vector<uint8_t> v = andTemplates(lev, n.levels[l], centreOffset(t, n, static_cast<int>(l)), T, &sim);
        if (sim >= o.min_similarity) near.push_back({sim, std::move(v)});
      }
      std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
      if (near.size() > static_cast<size_t>(o.neighbours)) near.resize(static_cast<size_t>(o.neighbours));
      for (auto& p : near) positives[l].push_back(std::move(p.second));
    }
    const FeatureSvmResult r = dttRefineTemplate(out, positives, pool, model.params, o);
    if (!r.kept.empty()) {
      fill0[k] = r.negative_fill_before;
      fill1[k] = r.negative_fill_after;
      npos[k] = r.positives;
    }
    cpu[k] = cpuMs() - c0;
    const int d = ++done;
    if (progress) {
      std::lock_guard<std::mutex> lock(progress_lock);
      progress(d, st.templates);
    }
  });
  st.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (size_t k = 0; k < ids.size(); ++k) {
    st.ms_per_template += cpu[k];
    st.fill_before += fill0[k];
    st.fill_after += fill1[k];
    st.mean_positives += npos[k];
    st.features_before += before[k].levels.empty() ? 0 : static_cast<int>(before[k].levels[0].features.size());
    const Template& t = model.templates[ids[k]];
    st.features_after += t.levels.empty() ? 0 : static_cast<int>(t.levels[0].features.size());
  }
  if (!ids.empty()) {
    const double n = static_cast<double>(ids.size());
    st.ms_per_template /= n;
    st.fill_before /= n;
    st.fill_after /= n;
    st.mean_positives /= n;
  }
  return st;
}

bool TemplateRefiner::refine(Template& t, const cv::Mat& view, const cv::Mat& mask, cv::Point origin0) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto positives = viewPositives(t, view, mask, origin0, params, backgrounds, jitter);
  const bool ok = !dttRefineTemplate(t, positives, pool, params, options).kept.empty();
  refined += ok;
  ++seen;
  ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return ok;
}

std::vector<cv::Mat> loadBackgrounds(const std::vector<std::string>& sources) {
  std::vector<cv::Mat> out;
  for (const std::string& f : listNegativeSources(sources)) {
    const cv::Mat b = cv::imread(f, cv::IMREAD_COLOR);
    if (!b.empty()) out.push_back(b);
  }
  return out;
}

}  // namespace dtt::learn
