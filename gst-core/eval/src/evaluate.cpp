// Matching detections to ground truth per image and object, and the per-object metrics.
#include "dtt/eval.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <set>

namespace dtt::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct GtRef {
  const GtInstance* inst;
  bool difficult;
};

struct DetRef {
  const DetectionRecord* det;
};

// Everything of one object in one image.
struct Cell {
  std::vector<GtRef> gts;
  std::vector<DetRef> dets;  // highest score first
};

enum class Outcome { Fp, Tp, Ignored };

// VOC greedy matching: highest score first, each detection to the unmatched (or difficult) GT of
// highest IoU >= thr. Detections on difficult GT are ignored; difficult GT is never used up.
std::vector<std::pair<Outcome, int>> matchCell(const Cell& c, double thr) {
  std::vector<bool> used(c.gts.size(), false);
  std::vector<std::pair<Outcome, int>> out;
  for (const auto& d : c.dets) {
    int best = -1;
    double best_iou = thr;
    for (size_t g = 0; g < c.gts.size(); ++g) {
      if (used[g] && !c.gts[g].difficult) continue;
      const double v = iou(d.det->box, c.gts[g].inst->box);
      if (v >= best_iou && (best < 0 || v > best_iou)) {
        best = static_cast<int>(g);
        best_iou = v;
      }
    }
    if (best < 0) {
      out.push_back({Outcome::Fp, -1});
    } else if (c.gts[best].difficult) {
      out.push_back({Outcome::Ignored, best});
    } else {
      used[best] = true;
      out.push_back({Outcome::Tp, best});
    }
  }
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2.0;
}

double mean(const std::vector<double>& v) {
  return v.empty() ? kNaN : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

std::string keyError(const DetectionsFile& d, const FrameDetections& f, const std::string& msg) {
  return d.path + ":" + std::to_string(f.line) + ": " + msg;
}

// Which GT image a detection line belongs to.
std::string imageKey(const GroundTruth& gt, const DetectionsFile& d, const FrameDetections& f, size_t index) {
  namespace fs = std::filesystem;
  switch (gt.format) {
    case GtFormat::Bop: {
      std::string name = f.image;
      if (name.empty()) {
        if (f.frame < 0) throw EvalError(keyError(d, f, "needs \"image\" or \"frame\" to find the BOP image"));
        if (f.frame >= static_cast<long long>(gt.frame_files.size()))
          throw EvalError(keyError(d, f, "frame " + std::to_string(f.frame) + " has no image in the scene's rgb/ (" +
                                             std::to_string(gt.frame_files.size()) + " files)"));
        name = gt.frame_files[f.frame];
      }
      const std::string stem = fs::path(name).stem().string();
      if (stem.empty() || stem.find_first_not_of("0123456789") != std::string::npos || stem.size() > 9)
        throw EvalError(keyError(d, f, "cannot take a BOP image id from \"" + name + "\" (expected e.g. 000003.png)"));
      return std::to_string(std::stol(stem));
    }
    case GtFormat::Vot:
      return std::to_string(f.frame >= 0 ? f.frame : static_cast<long long>(index));
    case GtFormat::JsonBoxes:
      if (!f.image.empty()) return fs::path(f.image).filename().string();
      if (f.frame >= 0) return "#" + std::to_string(f.frame);
      throw EvalError(keyError(d, f, "needs \"image\" or \"frame\" to find the GT image"));
  }
  return {};
}

// BOP's pose errors of a detection against its GT instance, the model's symmetries taken into
// account: MSPD (px, the largest distance between the model's projected vertices) and ADD (mm,
// the mean distance of the vertices; ADD-S, to the nearest vertex, for symmetric objects).
void bopErrors(const GtInstance& g, const DetectionRecord& d, const GroundTruth& gt, const cv::Matx33d& K,
               double& mspd, double& add) {
  const std::vector<cv::Vec3f>& pts = gt.points.at(g.obj_id);
  auto project = [&](const cv::Vec3d& X) {
    const cv::Vec3d p = K * X;
    return cv::Vec2d(p[0] / p[2], p[1] / p[2]);
  };
  std::vector<cv::Matx33d> symR = {cv::Matx33d::eye()};
  std::vector<cv::Vec3d> symt = {cv::Vec3d(0, 0, 0)};
  const auto sym = gt.symmetries.find(g.obj_id);
  if (sym != gt.symmetries.end()) {
    symR = sym->second.R;
    symt = sym->second.t;
  }
  std::vector<cv::Vec3d> est(pts.size());
  std::vector<cv::Vec2d> est2(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    est[i] = d.pose.R * cv::Vec3d(pts[i]) + d.pose.t;
    est2[i] = project(est[i]);
  }
  mspd = std::numeric_limits<double>::infinity();
  for (size_t s = 0; s < symR.size(); ++s) {
    double worst = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const cv::Vec3d X = g.pose.R * (symR[s] * cv::Vec3d(pts[i]) + symt[s]) + g.pose.t;
      worst = std::max(worst, cv::norm(project(X) - est2[i]));
    }
    mspd = std::min(mspd, worst);
  }
  std::vector<cv::Vec3d> truth(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) truth[i] = g.pose.R * cv::Vec3d(pts[i]) + g.pose.t;
  double sum = 0;
  if (sym == gt.symmetries.end()) {
    for (size_t i = 0; i < pts.size(); ++i) sum += cv::norm(truth[i] - est[i]);
  } else {  // ADD-S
    for (size_t i = 0; i < pts.size(); ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (size_t k = 0; k < pts.size(); ++k) best = std::min(best, cv::norm(est[i] - truth[k]));
      sum += best;
    }
  }
  add = sum / static_cast<double>(std::max<size_t>(1, pts.size()));
}

}  // namespace

EvalResult evaluate(const GroundTruth& gt, const DetectionsFile& dets, const EvalOptions& opts) {
  EvalResult res;
  res.format = gt.format;
  res.iou = opts.iou;
  res.difficult_below = opts.difficult_below;
  res.symmetry_aware = !gt.symmetries.empty();

  // The images scored are those of the detections file.
  std::map<std::string, const FrameDetections*> frames;
  std::map<std::string, int> first_line;
  for (size_t i = 0; i < dets.frames.size(); ++i) {
    const auto& f = dets.frames[i];
    const std::string key = imageKey(gt, dets, f, i);
    if (frames.count(key))
      throw EvalError(keyError(dets, f, "image \"" + key + "\" was already given on line " +
                                            std::to_string(first_line[key])));
    frames[key] = &f;
    first_line[key] = f.line;
    if (!gt.images.count(key))
      res.warnings.push_back(keyError(dets, f, "no ground truth for image \"" + key +
                                                   "\"; scored as an image without objects"));
  }
  res.images = static_cast<int>(frames.size());

  std::set<std::string> det_names;
  for (const auto& [key, f] : frames)
    for (const auto& d : f->detections) det_names.insert(d.object);

  // Object name of each GT instance.
  std::map<int, std::string> bop_name;
  for (const auto& [id, aliases] : gt.aliases) {
    bop_name[id] = aliases.front();
    for (const auto& a : aliases)
      if (det_names.count(a)) { bop_name[id] = a; break; }
  }
  std::string vot_name = opts.object;
  if (vot_name.empty()) vot_name = det_names.size() == 1 ? *det_names.begin() : "target";
  auto gtName = [&](const GtInstance& g) {
    if (gt.format == GtFormat::Vot) return vot_name;
    if (gt.format == GtFormat::Bop) return bop_name[g.obj_id];
    return g.object;
  };
  auto detName = [&](const DetectionRecord& d) -> const std::string& {
    return gt.format == GtFormat::Vot && opts.object.empty() ? vot_name : d.object;
  };
  auto wanted = [&](const std::string& name) { return opts.object.empty() || name == opts.object; };

  // object -> image -> cell
  std::map<std::string, std::map<std::string, Cell>> cells;
  for (const auto& [key, f] : frames) {
    auto git = gt.images.find(key);
    if (git != gt.images.end()) {
      for (const auto& g : git->second) {
        const std::string name = gtName(g);
        if (!wanted(name)) continue;
        // An empty box (BOP's fully hidden instances) cannot be found: never a miss.
        const bool difficult = g.difficult || g.visib_fract < opts.difficult_below || g.box.width <= 0 ||
                               g.box.height <= 0;
        cells[name][key].gts.push_back({&g, difficult});
      }
    }
    for (const auto& d : f->detections) {
      const std::string& name = detName(d);
      if (!wanted(name)) continue;
      cells[name][key].dets.push_back({&d});
    }
  }

  for (auto& [name, images] : cells) {
    ObjectMetrics m;
    m.name = name;
    std::vector<Scored> s50, s70, s_thr;
    std::vector<double> rot_errs, trans_errs, mspd_errs, add_errs;
    int bop_instances = 0;  // TPs whose errors could be computed (points, camera, poses)
    double diameter = 0;
    for (auto& cell : images) {
      // Plain references: C++17 lambdas cannot capture structured bindings (clang refuses).
      const auto& key = cell.first;
      auto& c = cell.second;
      std::stable_sort(c.dets.begin(), c.dets.end(),
                       [](const DetRef& a, const DetRef& b) { return a.det->score > b.det->score; });
      for (const auto& g : c.gts) (g.difficult ? m.difficult : m.gt)++;
      m.detections += static_cast<int>(c.dets.size());
      auto collect = [&](double thr, std::vector<Scored>& out, bool poses) {
        const auto res_cell = matchCell(c, thr);
        for (size_t i = 0; i < c.dets.size(); ++i) {
          if (res_cell[i].first == Outcome::Ignored) continue;
          const bool tp = res_cell[i].first == Outcome::Tp;
          out.push_back({c.dets[i].det->score, tp});
          if (!poses || !tp) continue;
          const GtInstance& g = *c.gts[res_cell[i].second].inst;
          const DetectionRecord& d = *c.dets[i].det;
          if (!g.pose.valid || !d.pose.valid) continue;
          double r = 0, t = 0;
          poseErrors(g, d.pose, gt, r, t);
          rot_errs.push_back(r);
          trans_errs.push_back(t);
          const auto cam = gt.cameras.find(key);
          if (gt.points.count(g.obj_id) && gt.diameters.count(g.obj_id) && cam != gt.cameras.end()) {
            double e_mspd = 0, e_add = 0;
            bopErrors(g, d, gt, cam->second, e_mspd, e_add);
            mspd_errs.push_back(e_mspd);
            add_errs.push_back(e_add);
            diameter = gt.diameters.at(g.obj_id);
            ++bop_instances;
          }
        }
      };
      collect(0.5, s50, false);
      collect(0.7, s70, false);
      collect(opts.iou, s_thr, true);
    }
    m.pr = prCurve(s_thr, m.gt);
    if (m.gt > 0) {
      m.ap50 = averagePrecision(prCurve(s50, m.gt));
      m.ap70 = averagePrecision(prCurve(s70, m.gt));
      m.auc = areaUnderCurve(m.pr);
      m.p_at_r50 = precisionAtRecall(m.pr, 0.5);
      m.p_at_r70 = precisionAtRecall(m.pr, 0.7);
      m.best_f1 = 0;
      m.best_f1_threshold = kNaN;
      int fp_at_best = 0;
      for (const auto& p : m.pr)
        if (p.f1 > m.best_f1) {
          m.best_f1 = p.f1;
          m.best_f1_threshold = p.threshold;
          fp_at_best = p.fp;
        }
      m.fppi = res.images > 0 ? static_cast<double>(fp_at_best) / res.images : 0.0;
    } else {
      // Without GT, recall is undefined; every kept detection is a false positive.
      m.ap50 = m.ap70 = m.auc = m.p_at_r50 = m.p_at_r70 = m.best_f1 = m.best_f1_threshold = kNaN;
      m.fppi = res.images > 0 && !m.pr.empty() ? static_cast<double>(m.pr.back().fp) / res.images : 0.0;
    }
    if (bop_instances > 0 && m.gt > 0) {
      double ar = 0;
      for (int k = 1; k <= 10; ++k) {
        int hits = 0;
        for (double e : mspd_errs) hits += e < 5.0 * k;
        ar += static_cast<double>(hits) / m.gt;
      }
      m.mspd_recall = ar / 10;
      int hits = 0;
      for (double e : add_errs) hits += e < 0.1 * diameter;
      m.add_recall = static_cast<double>(hits) / m.gt;
      m.mspd_median_px = median(mspd_errs);
    } else {
      m.mspd_recall = m.add_recall = m.mspd_median_px = kNaN;
    }
    m.pose_pairs = static_cast<int>(rot_errs.size());
    m.rot_err_median_deg = median(rot_errs);
    m.rot_err_mean_deg = mean(rot_errs);
    m.trans_err_median_mm = median(trans_errs);
    m.trans_err_mean_mm = mean(trans_errs);
    if (m.gt > 0 || m.detections > 0 || m.difficult > 0) res.objects.push_back(std::move(m));
  }

  // Mean over the objects with GT (an object without GT has no recall); counts are summed.
  ObjectMetrics& a = res.mean;
  a.name = "mean";
  std::vector<double> ap50, ap70, auc, p50, p70, f1, fppi, rot_med, rot_mean, tr_med, tr_mean, mspd, add, mspd_med;
  for (const auto& m : res.objects) {
    a.gt += m.gt;
    a.difficult += m.difficult;
    a.detections += m.detections;
    a.pose_pairs += m.pose_pairs;
    if (!m.has_gt()) continue;
    ap50.push_back(m.ap50); ap70.push_back(m.ap70); auc.push_back(m.auc);
    p50.push_back(m.p_at_r50); p70.push_back(m.p_at_r70); f1.push_back(m.best_f1); fppi.push_back(m.fppi);
    if (std::isfinite(m.mspd_recall)) {
      mspd.push_back(m.mspd_recall);
      add.push_back(m.add_recall);
      if (std::isfinite(m.mspd_median_px)) mspd_med.push_back(m.mspd_median_px);
    }
    if (m.pose_pairs > 0) {
      rot_med.push_back(m.rot_err_median_deg); rot_mean.push_back(m.rot_err_mean_deg);
      tr_med.push_back(m.trans_err_median_mm); tr_mean.push_back(m.trans_err_mean_mm);
    }
  }
  a.ap50 = mean(ap50); a.ap70 = mean(ap70); a.auc = mean(auc);
  a.p_at_r50 = mean(p50); a.p_at_r70 = mean(p70); a.best_f1 = mean(f1); a.fppi = mean(fppi);
  a.best_f1_threshold = kNaN;
  a.rot_err_median_deg = mean(rot_med); a.rot_err_mean_deg = mean(rot_mean);
  a.trans_err_median_mm = mean(tr_med); a.trans_err_mean_mm = mean(tr_mean);
  a.mspd_recall = mspd.empty() ? kNaN : mean(mspd);
  a.add_recall = add.empty() ? kNaN : mean(add);
  a.mspd_median_px = mspd_med.empty() ? kNaN : mean(mspd_med);
  return res;
}

void poseErrors(const GtInstance& g, const Pose& pose, const GroundTruth& gt, double& rot, double& trans) {
  auto sym = gt.symmetries.find(g.obj_id);
  if (g.obj_id == 0 || sym == gt.symmetries.end()) {
    rot = rotationErrorDeg(g.pose.R, pose.R);
    trans = cv::norm(g.pose.t - pose.t);
    return;
  }
  // The GT pose composed with each model symmetry is an equally right answer; take the closest.
  rot = std::numeric_limits<double>::infinity();
  for (size_t s = 0; s < sym->second.R.size(); ++s) {
    const double r = rotationErrorDeg(g.pose.R * sym->second.R[s], pose.R);
    if (r < rot) {
      rot = r;
      trans = cv::norm(g.pose.R * sym->second.t[s] + g.pose.t - pose.t);
    }
  }
}

}  // namespace dtt::eval
