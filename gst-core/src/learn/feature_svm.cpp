#include "dtt/learn/feature_svm.hpp"

#include "dtt/simd.hpp"

#include <linear.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <stdexcept>

namespace dtt::learn {
namespace {

void quiet(const char*) {}  // liblinear prints its iterations otherwise

}  // namespace

std::vector<uint8_t> andTemplates(const TemplateLevel& level, const TemplateLevel& other, cv::Point offset, int spread,
                                  float* similarity) {
  // The neighbour's features as a spread bitmask image in the template's frame, with room for
  // the shifts.
  const int r = std::max(0, spread / 2), pad = r + spread + 1;
  cv::Mat mask(level.height + 2 * pad + 1, level.width + 2 * pad + 1, CV_8U, cv::Scalar(0));
  for (const Feature& f : other.features) {
    const int x0 = f.x + offset.x + pad, y0 = f.y + offset.y + pad;
    for (int y = std::max(0, y0 - r); y <= std::min(mask.rows - 1, y0 + r); ++y)
      for (int x = std::max(0, x0 - r); x <= std::min(mask.cols - 1, x0 + r); ++x)
        mask.at<uint8_t>(y, x) |= static_cast<uint8_t>(1u << f.label);
  }
  const size_t n = level.features.size();
  std::vector<uint8_t> best(n, 0), v(n);
  int best_sum = -1;
  for (int dy = -spread; dy <= spread; ++dy)
    for (int dx = -spread; dx <= spread; ++dx) {
      int sum = 0;
      for (size_t i = 0; i < n; ++i) {
        const Feature& f = level.features[i];
        v[i] = simd::responseOf(f.label, mask.at<uint8_t>(f.y + pad - dy, f.x + pad - dx));
        sum += v[i];
      }
      if (sum > best_sum) {
        best_sum = sum;
        best = v;
      }
    }
  if (similarity) *similarity = n ? 100.0f * static_cast<float>(best_sum) / (kMaxResponse * static_cast<float>(n)) : 0.0f;
  return best;
}

FeatureSvmResult selectByFeatureSvm(const TemplateLevel& level, const std::vector<std::vector<uint8_t>>& positives,
                                    const NegativePool& pool, const FeatureSvmOptions& o) {
  const size_t n = level.features.size();
  if (n == 0) throw std::invalid_argument("feature SVM: the template has no features");
  if (pool.windows.empty()) throw std::invalid_argument("feature SVM: the negative pool is empty");
  if (o.level < 0 || o.level >= pool.levels()) throw std::invalid_argument("feature SVM: the pool lacks that level");
  std::vector<std::vector<uint8_t>> rows;
  rows.emplace_back(n, static_cast<uint8_t>(kMaxResponse));  // the template itself
  for (const auto& p : positives) {
    if (p.size() != n) throw std::invalid_argument("feature SVM: a positive does not have the template's features");
    rows.push_back(p);
  }
  const size_t num_pos = rows.size();
  // Negatives: windows where the level fits, drawn without replacement from a fixed-seed order.
  std::vector<size_t> order(pool.windows.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(o.seed));
  FeatureSvmResult res;
  std::vector<uint8_t> v(n);
  for (size_t k : order) {
    if (static_cast<int>(rows.size() - num_pos) >= o.negatives) break;
    if (!fits(pool, k, o.level, level.width, level.height)) continue;
    andWindow(pool, k, o.level, level, v.data());
    rows.push_back(v);
  }
  res.positives = static_cast<int>(num_pos);
  res.negatives = static_cast<int>(rows.size() - num_pos);
  if (res.negatives == 0) throw std::invalid_argument("feature SVM: the template fits no negative window");

  // liblinear: sparse rows of the responses scaled to 0..1 (1-based indices), no bias term (a
  // constant feature would soak up the class balance instead of the template's features).
  std::vector<std::vector<feature_node>> nodes(rows.size());
  std::vector<feature_node*> x(rows.size());
  std::vector<double> y(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t i = 0; i < n; ++i)
      if (rows[r][i]) nodes[r].push_back({static_cast<int>(i) + 1, rows[r][i] / static_cast<double>(kMaxResponse)});
    nodes[r].push_back({-1, 0.0});
    x[r] = nodes[r].data();
    y[r] = r < num_pos ? 1.0 : -1.0;
  }
  problem prob{};
  prob.l = static_cast<int>(rows.size());
  prob.n = static_cast<int>(n);
  prob.y = y.data();
  prob.x = x.data();
  prob.bias = -1;
  int labels[2] = {1, -1};
  double class_weight[2] = {static_cast<double>(res.negatives) / static_cast<double>(num_pos), 1.0};
  parameter param{};
  // The primal solver (trust-region Newton) draws no random numbers: the dual one shuffles with the
  // C library's shared rand(), which makes results depend on other threads' training.
  param.solver_type = L2R_L2LOSS_SVC;
  param.eps = 0.01;
  param.C = o.C;
  param.nr_weight = 2;
  param.weight_label = labels;
  param.weight = class_weight;
  if (const char* err = check_parameter(&prob, &param)) throw std::invalid_argument(std::string("feature SVM: ") + err);
  set_print_string_function(quiet);
  model* m = train(&prob, &param);
  const double sign = m->label[0] == 1 ? 1.0 : -1.0;  // w scores the first label liblinear saw
  res.weights.resize(n);
  for (size_t i = 0; i < n; ++i) res.weights[i] = sign * get_decfun_coef(m, static_cast<int>(i) + 1, 0);
  free_and_destroy_model(&m);

  std::vector<int> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return res.weights[a] > res.weights[b]; });
  // The R features of largest weight, dropping those the SVM weighs <= 0; but never fewer than
  // half of R (or of the level), so that a template the clutter resembles everywhere keeps its
  // least bad features instead of collapsing.
  const size_t want = o.keep > 0 ? std::min(n, static_cast<size_t>(o.keep)) : n;
  const size_t floor_count = std::max<size_t>(std::min<size_t>(8, n), want / 2);
  for (int i : idx) {
    if (res.kept.size() >= want || (res.weights[i] <= 0 && res.kept.size() >= floor_count)) break;
    res.kept.push_back(i);
  }
  // How high clutter scores on the template, before and after.
  double before = 0, after = 0;
  for (size_t r = num_pos; r < rows.size(); ++r) {
    before += std::accumulate(rows[r].begin(), rows[r].end(), 0.0) / (kMaxResponse * static_cast<double>(n));
    double hit = 0;
    for (int i : res.kept) hit += rows[r][i];
    after += res.kept.empty() ? 0.0 : hit / (kMaxResponse * static_cast<double>(res.kept.size()));
  }
  res.negative_fill_before = before / res.negatives;
  res.negative_fill_after = after / res.negatives;
  return res;
}

TemplateLevel keepFeatures(const TemplateLevel& level, const std::vector<int>& kept) {
  TemplateLevel out = level;
  std::vector<int> sorted = kept;
  std::sort(sorted.begin(), sorted.end());
  out.features.clear();
  for (int i : sorted) out.features.push_back(level.features.at(static_cast<size_t>(i)));
  return out;
}

}  // namespace dtt::learn
