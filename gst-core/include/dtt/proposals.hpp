// Class-agnostic region proposals from the engine itself, for object ranking (dtt/rank.hpp) when
// nothing upstream gives regions: a few templates of every object, chosen to cover its views
// (learn::representativeTemplates), are matched over the frame at a low threshold, and their
// best detections, whatever their object, are kept as regions after an overlap suppression
// across objects. The network then says which object each region holds, and first-match search
// looks for it there with all its templates.
#pragma once

#include "dtt/matcher.hpp"
#include "dtt/model.hpp"
#include "dtt/pyramid.hpp"

#include <memory>
#include <vector>

namespace dtt {

struct ProposalOptions {
  // Templates per object that propose (chosen once, when the proposer is made). More find more
  // views at the cost of time in proportion (docs/RANKING.md has the measured trade). 0 = all.
  int templates_per_object = 16;
  // Stop at the coarsest level (MatchOptions::coarse_only): the proposals are its candidates at
  // the coarse gate of `threshold`, at their coarse scores, up to a coarse cell off.
  bool coarse = false;
  // Full-resolution score a proposing detection needs, percent. Lower than the matching
  // threshold: a few templates meet a view less well than all of them do. 70 costs four times
  // as much as 80 on LM-O (more candidates pass the coarse gate) and holds no more instances.
  float threshold = 80.0f;
  // Colour check of the proposing detections (MatchOptions::color_check; needs the colour map;
  // not in the coarse pass).
  float color_check = defaults::kColorCheck;
  int max_regions = 8;     // the best N regions after the suppression (0 = all)
  float overlap = 0.3f;    // IoU above which a weaker proposal goes, whatever its object
};

struct Proposal {
  cv::Rect2d box;      // frame pixels: the proposing template's object box
  float score = 0;     // its score, percent
  int object_id = -1;  // the object whose template proposed it (a hint, not a class)
};

class RegionProposer {
 public:
  // Picks the proposing templates of `model` (every object's, only templates with all pyramid
  // levels). Throws std::invalid_argument on bad options.
  RegionProposer(const Model& model, const ProposalOptions& options = ProposalOptions());

  const ProposalOptions& options() const { return options_; }
  // The proposing templates as a model of their own (the same parameters and objects).
  const Model& model() const { return matcher_->model(); }
  // Template ids in the source model of the proposing templates, object after object.
  const std::vector<int>& sourceTemplates() const { return source_; }

  // The regions of a frame, best first. `pyramid` is built with the source model's parameters
  // (and its colour map when the colour check is on); a pyramid of part of the frame proposes
  // in that part, with `threads` worker threads. `color_check` false leaves the options' colour
  // check out (frames without colour; the coarse pass never has one). Throws
  // std::invalid_argument like Matcher::match (a colour check on a pyramid without colour map).
  std::vector<Proposal> propose(const FeaturePyramid& pyramid, int threads = defaults::kThreads,
                                MatchTimings* timings = nullptr, bool color_check = true) const;

 private:
  ProposalOptions options_;
  std::vector<int> source_;
  std::shared_ptr<const Matcher> matcher_;
};

}  // namespace dtt
