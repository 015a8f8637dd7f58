// The summary line and the report folder: Markdown, CSV and the PR plots.
#include "dtt/eval.hpp"
#include "plot.hpp"

#include <opencv2/imgcodecs.hpp>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace dtt::eval {
namespace {

nlohmann::json num(double v, int digits = 4) {
  if (!std::isfinite(v)) return nullptr;
  const double f = std::pow(10.0, digits);
  return std::round(v * f) / f;
}

nlohmann::json metricsJson(const ObjectMetrics& m, bool with_threshold) {
  nlohmann::json j;
  j["ap50"] = num(m.ap50);
  j["ap70"] = num(m.ap70);
  j["auc"] = num(m.auc);
  j["p_at_r50"] = num(m.p_at_r50);
  j["p_at_r70"] = num(m.p_at_r70);
  j["best_f1"] = num(m.best_f1);
  if (with_threshold) j["best_f1_threshold"] = num(m.best_f1_threshold, 2);
  j["fppi"] = num(m.fppi);
  j["rot_err_median_deg"] = num(m.rot_err_median_deg, 2);
  j["rot_err_mean_deg"] = num(m.rot_err_mean_deg, 2);
  j["trans_err_median_mm"] = num(m.trans_err_median_mm, 2);
  j["trans_err_mean_mm"] = num(m.trans_err_mean_mm, 2);
  j["mspd_recall"] = num(m.mspd_recall);
  j["add_recall"] = num(m.add_recall);
  j["mspd_median_px"] = num(m.mspd_median_px, 2);
  j["pose_pairs"] = m.pose_pairs;
  j["gt"] = m.gt;
  j["difficult"] = m.difficult;
  j["detections"] = m.detections;
  return j;
}

const char* formatName(GtFormat f) {
  switch (f) {
    case GtFormat::Bop: return "bop";
    case GtFormat::Vot: return "vot";
    case GtFormat::JsonBoxes: return "json";
  }
  return "?";
}

std::string cell(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Object names become file names: keep letters, digits, '-' and '_'.
std::string fileSafe(const std::string& name) {
  std::string s;
  for (char c : name) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return s.empty() ? "_" : s;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string markdown(const EvalResult& r) {
  std::ostringstream md;
  md << "# Evaluation\n\n"
     << r.images << " images, ground truth format " << formatName(r.format) << ", IoU threshold " << r.iou
     << " for AuC, P@R, F1, FPPI and pose errors";
  if (r.difficult_below > 0) md << "; instances with visible fraction < " << r.difficult_below << " are difficult";
  md << ".\n\n| object | GT | difficult | detections | AP@0.5 | AP@0.7 | AuC | P@R50 | P@R70 | best F1 | F1 threshold "
        "| FPPI | rot. err. median (deg) | transl. err. median (mm) | MSPD recall | ADD(-S) recall |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  auto row = [&](const ObjectMetrics& m, bool mean) {
    md << "| " << (mean ? "**mean**" : m.name) << " | " << m.gt << " | " << m.difficult << " | " << m.detections
       << " | " << cell(m.ap50) << " | " << cell(m.ap70) << " | " << cell(m.auc) << " | " << cell(m.p_at_r50)
       << " | " << cell(m.p_at_r70) << " | " << cell(m.best_f1) << " | " << cell(m.best_f1_threshold, 1) << " | "
       << cell(m.fppi) << " | " << cell(m.rot_err_median_deg, 1) << " | " << cell(m.trans_err_median_mm, 1)
       << " | " << cell(m.mspd_recall) << " | " << cell(m.add_recall) << " |\n";
  };
  for (const auto& m : r.objects) row(m, false);
  row(r.mean, true);
  if (!r.symmetry_aware) md << "\nRotation errors ignore object symmetries (no models_info.json symmetries).\n";
  return md.str();
}

std::string metricsCsv(const EvalResult& r) {
  std::ostringstream c;
  c << "object,gt,difficult,detections,ap50,ap70,auc,p_at_r50,p_at_r70,best_f1,best_f1_threshold,fppi,"
       "pose_pairs,rot_err_median_deg,rot_err_mean_deg,trans_err_median_mm,trans_err_mean_mm\n";
  auto v = [](double x) { return std::isfinite(x) ? cell(x, 6) : std::string(); };
  auto row = [&](const ObjectMetrics& m) {
    c << csvField(m.name) << ',' << m.gt << ',' << m.difficult << ',' << m.detections << ',' << v(m.ap50) << ','
      << v(m.ap70) << ',' << v(m.auc) << ',' << v(m.p_at_r50) << ',' << v(m.p_at_r70) << ',' << v(m.best_f1) << ','
      << v(m.best_f1_threshold) << ',' << v(m.fppi) << ',' << m.pose_pairs << ',' << v(m.rot_err_median_deg) << ','
      << v(m.rot_err_mean_deg) << ',' << v(m.trans_err_median_mm) << ',' << v(m.trans_err_mean_mm) << '\n';
  };
  for (const auto& m : r.objects) row(m);
  row(r.mean);
  return c.str();
}

std::string prCsv(const ObjectMetrics& m) {
  std::ostringstream c;
  c << "threshold,precision,recall,f1,tp,fp\n";
  for (const auto& p : m.pr)
    c << cell(p.threshold, 4) << ',' << cell(p.precision, 6) << ',' << cell(p.recall, 6) << ',' << cell(p.f1, 6)
      << ',' << p.tp << ',' << p.fp << '\n';
  return c.str();
}

std::string png(const cv::Mat& img, const std::string& what) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) throw EvalError(what + ": PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

}  // namespace

nlohmann::json summaryJson(const EvalResult& r) {
  nlohmann::json j;
  j["objects"] = nlohmann::json::object();
  for (const auto& m : r.objects) j["objects"][m.name] = metricsJson(m, true);
  j["mean"] = metricsJson(r.mean, false);
  j["images"] = r.images;
  j["iou"] = r.iou;
  j["difficult_below"] = r.difficult_below;
  j["gt_format"] = formatName(r.format);
  j["symmetry_aware"] = r.symmetry_aware;
  return j;
}

void writeFileAtomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw EvalError(path + ": cannot write (" + tmp + ")");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw EvalError(path + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw EvalError(path + ": cannot rename the temporary file into place");
  }
}

void writeReport(const EvalResult& r, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw EvalError(dir + ": cannot create the output folder");
  const fs::path d(dir);
  writeFileAtomic((d / "summary.md").string(), markdown(r));
  writeFileAtomic((d / "summary.json").string(), summaryJson(r).dump(2) + "\n");
  writeFileAtomic((d / "metrics.csv").string(), metricsCsv(r));
  std::vector<PlotCurve> all;
  for (const auto& m : r.objects) {
    const std::string base = "pr_" + fileSafe(m.name);
    writeFileAtomic((d / (base + ".csv")).string(), prCsv(m));
    if (!m.has_gt()) continue;  // no recall axis without GT
    PlotCurve c{m.name, m.pr, m.auc};
    writeFileAtomic((d / (base + ".png")).string(),
                    png(plotPrCurves({c}, "PR curve: " + m.name + " (IoU " + cell(r.iou, 2) + ")"), base));
    all.push_back(c);
  }
  writeFileAtomic((d / "pr_all.png").string(),
                  png(plotPrCurves(all, "PR curves, all objects (IoU " + cell(r.iou, 2) + ")"), "pr_all"));
}

}  // namespace dtt::eval
