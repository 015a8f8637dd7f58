// DTT-OPT at scale: milliseconds per VGA frame against the number of templates, exhaustive
// LINE-2D matching against the cascades of the same templates, their recall, and what each
// cascade stage rejects. Template sets are cut from LM-O frames as in bench-linemod.
#include "lmo_data.hpp"
#include "stats.hpp"
#include "lmo_templates.hpp"

#include "dtt/learn/calibration.hpp"
#include "dtt/learn/dtt_opt.hpp"
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/pyramid.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

namespace {

using dtt::bench::median;
using dtt::bench::parseCounts;
using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a) { return std::chrono::duration<double, std::milli>(Clock::now() - a).count(); }

// Instances (visible >= 50 %) with a detection of their object at IoU >= 0.5, by the template's extent.
int found(const dtt::bench::Frame& f, const dtt::Model& m, const std::vector<dtt::Match>& dets, int& total) {
  int hits = 0;
  for (const auto& g : f.gt) {
    if (g.visib_fract < 0.5) continue;
    ++total;
    for (const dtt::Match& d : dets) {
      const dtt::TemplateLevel& l0 = m.templates[d.template_id].levels[0];
      if (std::stoi(m.objects[d.object_id].name) == g.obj_id &&
          dtt::iou(cv::Rect(d.x, d.y, l0.width, l0.height), g.box) >= 0.5f) {
        ++hits;
        break;
      }
    }
  }
  return hits;
}

void help() {
  std::printf(
      "Usage: dtt-bench-cascade [--data DIR] [--counts 1000,4000,8000,16000,30000] [options]\n"
      "Cuts template sets from LM-O frames (as bench-linemod), builds DTT-OPT cascades and calibrated\n"
      "scores for each set, and times exhaustive matching, the cascades alone and DTT-OPT (cascades and\n"
      "calibrated scores) on one held-out VGA frame (one thread, in turns; then two threads), with\n"
      "recall on every K-th frame. Prints a table; --json writes the figures.\n\n"
      "  --threshold PCT       detection threshold (default 80, as bench-linemod)\n"
      "  --pyramid T0,T1,..    spreading per level (default 5,8, cv::linemod's)\n"
      "  --per-cluster N       templates per cluster, per object (default 150: 12 for 1,800)\n"
      "  --bag-acceptance F    share of training bags the cascades must keep (default 1)\n"
      "  --rounds N            boosting rounds per cluster (default 24)\n"
      "  --cascade-best K      per window that passes a cascade, only the K members that score best\n"
      "                        there go on to the finer levels (default 0: all)\n"
      "  --bootstrap           retrain each cluster with the pool windows its first cascade passes\n"
      "  --negatives DIR       negative images (default: opencv-doc's)\n"
      "  --cache DIR           negative pool cache (default the user's cache folder)\n"
      "  --test-every K        recall frames (default 10; held out from cutting)\n"
      "  --repeat N            timing turns (default 9)\n"
      "  --save-models PREFIX  write each count's models to PREFIX-N-exhaustive.dttm and PREFIX-N-dtt-opt.dttm\n"
      "  --load-models PREFIX  time and score models written by --save-models instead of building them\n"
      "                        (build times are then not measured)\n"
      "  --json FILE           write the figures\n");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dtt;
  std::string data, json_out, save_prefix, load_prefix, negatives = learn::defaultNegativeFolder(), cache = learn::defaultCacheFolder();
  std::vector<int> counts = {1000, 4000, 8000, 16000, 30000};
  float threshold = 80;
  int cascade_best = 0;
  int per_cluster = 150, test_every = 10, repeat = 9, rounds = learn::BoostOptions().rounds;
  double bag_acceptance = 1.0;
  bool bootstrap = false;
  std::vector<int> pyramid = {5, 8};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "dtt-bench-cascade: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--data") data = next();
      else if (a == "--counts") counts = parseCounts(next());
      else if (a == "--threshold") threshold = std::stof(next());
      else if (a == "--per-cluster") per_cluster = std::max(1, std::stoi(next()));
      else if (a == "--negatives") negatives = next();
      else if (a == "--bag-acceptance") bag_acceptance = std::stod(next());
      else if (a == "--bootstrap") bootstrap = true;
      else if (a == "--cascade-best") cascade_best = std::max(0, std::stoi(next()));
      else if (a == "--rounds") rounds = std::max(1, std::stoi(next()));
      else if (a == "--cache") cache = next();
      else if (a == "--test-every") test_every = std::max(2, std::stoi(next()));
      else if (a == "--repeat") repeat = std::max(1, std::stoi(next()));
      else if (a == "--json") json_out = next();
      else if (a == "--save-models") save_prefix = next();
      else if (a == "--load-models") load_prefix = next();
      else if (a == "--pyramid") {
        if (!Params::parseSpreading(next(), pyramid)) throw std::invalid_argument("bad --pyramid");
      } else if (a == "--help" || a == "-h") {
        help();
        return 0;
      } else {
        std::fprintf(stderr, "dtt-bench-cascade: unknown argument %s (try --help)\n", a.c_str());
        return 2;
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "dtt-bench-cascade: bad value for %s\n", a.c_str());
      return 2;
    }
  }
  if (counts.empty()) return 2;
  try {
    const std::vector<bench::Frame> frames = bench::loadLmoScene(bench::dataDir(data));
    std::vector<bench::Frame> test, cut;
    for (size_t i = 0; i < frames.size(); ++i) (i % test_every == 0 ? test : cut).push_back(frames[i]);
    Model all;
    all.params.T = pyramid;
    if (const std::string e = all.params.validate(); !e.empty()) throw std::invalid_argument("--pyramid: " + e);
    std::map<int, learn::PositiveView> views;
    learn::NegativePool pool;
    if (load_prefix.empty()) {
      const auto t_cut = Clock::now();
      bench::cutLmoTemplates(all, cut, *std::max_element(counts.begin(), counts.end()),
                             [&](const Template& t, const cv::Mat& v, cv::Point o0) {
                               views[t.id] = learn::positiveFromImage(t, v, o0, all.params);
                             });
      std::fprintf(stderr, "dtt-bench-cascade: cut %zu templates (%.1f s)\n", all.templates.size(), ms(t_cut) / 1000);
      std::string note;
      pool = learn::cachedNegativePool({negatives}, all.params, learn::NegativeOptions(), cache, nullptr, &note);
      std::fprintf(stderr, "dtt-bench-cascade: negative pool %zu images, %zu windows (%s)\n", pool.images(),
                   pool.windows.size(), note.c_str());
    }
    std::vector<int> order(all.templates.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::shuffle(order.begin(), order.end(), std::mt19937(1));
    const cv::Mat timing_frame = cv::imread(test[0].path, cv::IMREAD_COLOR);
    std::vector<cv::Mat> test_images;
    for (const auto& f : test) test_images.push_back(cv::imread(f.path, cv::IMREAD_COLOR));

    nlohmann::json report = {{"frame", test[0].path}, {"threshold", threshold}, {"pyramid", pyramid},
                             {"per_cluster", per_cluster}, {"bag_acceptance", bag_acceptance}, {"bootstrap", bootstrap}, {"rounds", rounds}, {"cascade_best", cascade_best}, {"test_frames", test.size()}, {"rows", nlohmann::json::array()}};
    std::printf("| templates | clusters | build s | exhaustive ms | cascades ms | dtt-opt ms | speed-up cascades | dtt-opt |"
                " exhaustive 2 thr | dtt-opt 2 thr | recall exhaustive | cascades | dtt-opt | detections kept | windows passing |\n");
    std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int n : counts) {
      const std::string prefix_n = "-" + std::to_string(n);
      std::shared_ptr<Model> exh, opt_model;
      double build_s = 0, cascades_s = 0, worst_object_s = 0;
      if (!load_prefix.empty()) {
        exh = std::make_shared<Model>(loadModel(load_prefix + prefix_n + "-exhaustive.dttm"));
        opt_model = std::make_shared<Model>(loadModel(load_prefix + prefix_n + "-dtt-opt.dttm"));
        if (!exh->params.sameMaps(opt_model->params) || exh->templates.size() != opt_model->templates.size())
          throw std::invalid_argument(load_prefix + prefix_n + ": the two models do not hold the same templates");
        all.params = exh->params;
      } else {  // cut, build and calibrate
        n = std::min<int>(n, static_cast<int>(order.size()));
        exh = std::make_shared<Model>();
        exh->params = all.params;
        exh->objects = all.objects;
        exh->shapes = all.shapes;
        std::vector<learn::PositiveView> pos;
        for (int i = 0; i < n; ++i) {
          const int id = exh->addTemplate(all.templates[order[i]]);
          auto it = views.find(order[i]);
          if (it == views.end()) continue;
          pos.push_back(it->second);
          pos.back().template_id = id;
        }
        opt_model = std::make_shared<Model>(*exh);
        const auto t_build = Clock::now();
        for (size_t o = 0; o < opt_model->objects.size(); ++o) {
          const int count = opt_model->templateCount(static_cast<int>(o));
          if (count == 0) continue;
          learn::DttOptOptions oo;
          oo.cluster.clusters = std::max(1, (count + per_cluster / 2) / per_cluster);
          oo.bag_acceptance = bag_acceptance;
          oo.bootstrap = bootstrap;
          oo.boost.rounds = rounds;
          learn::CascadeStats cs;
          learn::setCascades(*opt_model, static_cast<int>(o), learn::buildCascades(*opt_model, static_cast<int>(o), pos, pool, oo, &cs));
          worst_object_s = std::max(worst_object_s, cs.total_ms / 1000);
        }
        cascades_s = ms(t_build) / 1000;
        learn::calibrateScores(*opt_model, pool);
        build_s = ms(t_build) / 1000;
        if (!save_prefix.empty()) {
          saveModel(*exh, save_prefix + prefix_n + "-exhaustive.dttm");
          saveModel(*opt_model, save_prefix + prefix_n + "-dtt-opt.dttm");
        }
      }
      const Matcher me(exh), mc(opt_model);
      PyramidBuilder builder(all.params);
      MatchOptions o1;
      o1.threshold = threshold;
      o1.method = MatchMethod::Exhaustive;
      MatchOptions c1 = o1;  // the cascades alone: plain scores
      c1.method = MatchMethod::Auto;
      c1.calibrated = false;
      c1.cascade_best = cascade_best;
      MatchOptions d1 = c1;  // DTT-OPT: cascades and calibrated scores
      d1.calibrated = true;
      std::vector<double> te, tc, td, ratio, ratio_d;
      for (int r = 0; r < repeat; ++r) {
        auto a = Clock::now();
        me.match(*builder.build(timing_frame), o1);
        te.push_back(ms(a));
        a = Clock::now();
        mc.match(*builder.build(timing_frame), c1);
        tc.push_back(ms(a));
        a = Clock::now();
        mc.match(*builder.build(timing_frame), d1);
        td.push_back(ms(a));
        ratio.push_back(te.back() / tc.back());
        ratio_d.push_back(te.back() / td.back());
      }
      MatchOptions o2 = o1, d2 = d1;
      o2.threads = d2.threads = 2;
      std::vector<double> te2, td2;
      for (int r = 0; r < repeat; ++r) {
        auto a = Clock::now();
        me.match(*builder.build(timing_frame), o2);
        te2.push_back(ms(a));
        a = Clock::now();
        mc.match(*builder.build(timing_frame), d2);
        td2.push_back(ms(a));
      }
      int hits_e = 0, hits_c = 0, hits_d = 0, total_e = 0, total_c = 0, total_d = 0;
      size_t kept = 0, exhaustive_dets = 0;
      MatchTimings sum;
      for (size_t k = 0; k < test.size(); ++k) {
        const auto pyr = builder.build(test_images[k]);
        const auto de = me.match(*pyr, o1);
        MatchTimings mt;
        const auto dc = mc.match(*pyr, c1, &mt);
        hits_e += found(test[k], *exh, de, total_e);
        hits_c += found(test[k], *opt_model, dc, total_c);
        hits_d += found(test[k], *opt_model, mc.match(*pyr, d1), total_d);
        std::set<std::tuple<int, int, int>> in_c;
        for (const Match& m : dc) in_c.insert({m.template_id, m.x, m.y});
        for (const Match& m : de) kept += in_c.count({m.template_id, m.x, m.y});
        exhaustive_dets += de.size();
        sum.addCounts(mt);
      }
      const double re = total_e ? double(hits_e) / total_e : 0, rc = total_c ? double(hits_c) / total_c : 0;
      const double rd = total_d ? double(hits_d) / total_d : 0;
      const double kept_share = exhaustive_dets ? double(kept) / exhaustive_dets : 1.0;
      const double pass = sum.windows ? double(sum.windows_passed) / sum.windows : 0;
      std::printf("| %d | %zu | %.1f | %.1f | %.1f | %.1f | %.2fx | %.2fx | %.1f | %.1f | %.3f | %.3f | %.3f | %.3f | %.3f |\n",
                  n, opt_model->cascades.size(), build_s, median(te), median(tc), median(td), median(ratio),
                  median(ratio_d), median(te2), median(td2), re, rc, rd, kept_share, pass);
      std::fflush(stdout);
      nlohmann::json stages = nlohmann::json::array();
      for (size_t i = 0; i < sum.stage_in.size(); ++i)
        stages.push_back({{"in", sum.stage_in[i]}, {"rejected", sum.stage_rejected[i]},
                          {"rejected_share", sum.stage_in[i] ? double(sum.stage_rejected[i]) / sum.stage_in[i] : 0.0}});
      report["rows"].push_back({{"templates", n}, {"clusters", opt_model->cascades.size()}, {"build_s", build_s},
                                {"cascades_build_s", cascades_s}, {"cascades_build_s_worst_object", worst_object_s},
                                {"exhaustive_ms_1thread", median(te)}, {"cascades_ms_1thread", median(tc)},
                                {"dtt_opt_ms_1thread", median(td)}, {"speedup_cascades_median", median(ratio)},
                                {"speedup_dtt_opt_median", median(ratio_d)}, {"exhaustive_ms_2threads", median(te2)},
                                {"dtt_opt_ms_2threads", median(td2)}, {"recall_exhaustive", re},
                                {"recall_cascades", rc}, {"recall_dtt_opt", rd},
                                {"instances", total_e}, {"exhaustive_detections_kept", kept_share},
                                {"windows", sum.windows}, {"windows_passed", sum.windows_passed}, {"stages", stages}});
    }
    if (!json_out.empty()) std::ofstream(json_out) << report.dump(2) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dtt-bench-cascade: %s\n", e.what());
    return 1;
  }
}
