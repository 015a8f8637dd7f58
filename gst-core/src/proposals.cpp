#include "dtt/proposals.hpp"

#include "dtt/learn/cluster.hpp"
#include "dtt/nms.hpp"

#include <stdexcept>
#include <string>

namespace dtt {

RegionProposer::RegionProposer(const Model& model, const ProposalOptions& options) : options_(options) {
  const ProposalOptions& o = options_;
  if (o.templates_per_object < 0) throw std::invalid_argument("proposals: templates per object must be 0 (all) or more");
  if (!(o.threshold >= 0 && o.threshold <= 100)) throw std::invalid_argument("proposals: threshold must be 0..100");
  if (!(o.color_check >= 0 && o.color_check <= 1)) throw std::invalid_argument("proposals: colour check must be 0..1");
  if (o.max_regions < 0) throw std::invalid_argument("proposals: max regions must be 0 or more");
  if (!(o.overlap >= 0 && o.overlap <= 1)) throw std::invalid_argument("proposals: overlap must be 0..1");
  auto sub = std::make_shared<Model>();
  sub->params = model.params;
  sub->objects = model.objects;
  sub->camera = model.camera;
  std::vector<std::vector<int>> per_object(model.objects.size());
  for (const Template& t : model.templates)
    if (t.levels.size() == static_cast<size_t>(model.params.levels()) && t.object_id >= 0 &&
        t.object_id < static_cast<int>(model.objects.size()))
      per_object[t.object_id].push_back(t.id);
  for (const std::vector<int>& ids : per_object) {
    if (ids.empty()) continue;
    const std::vector<int> chosen =
        o.templates_per_object == 0 ? ids : learn::representativeTemplates(model, ids, o.templates_per_object);
    for (int id : chosen) {
      Template t = model.templates[id];
      t.shape_id = -1;  // the shapes stay in the source model; a proposal needs only the box
      sub->addTemplate(std::move(t));
      source_.push_back(id);
    }
  }
  matcher_ = std::make_shared<const Matcher>(std::move(sub));
}

std::vector<Proposal> RegionProposer::propose(const FeaturePyramid& pyramid, int threads, MatchTimings* timings,
                                              bool color_check) const {
  MatchOptions mo;
  mo.method = MatchMethod::Exhaustive;
  mo.threshold = options_.threshold;
  mo.color_check = color_check && !options_.coarse ? options_.color_check : 0.0f;
  mo.calibrated = false;
  mo.threads = threads;
  mo.coarse_only = options_.coarse;
  const std::vector<Match> found = matcher_->match(pyramid, mo, timings);
  NmsOptions n;
  n.iou = options_.overlap;
  n.mode = NmsMode::AcrossObjects;
  n.max_detections = options_.max_regions;
  std::vector<Proposal> out;
  for (const Match& m : nms(found, n)) out.push_back({cv::Rect2d(m.box), m.score, m.object_id});
  return out;
}

}  // namespace dtt
