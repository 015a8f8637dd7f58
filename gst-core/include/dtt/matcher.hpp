// Template matching over a FeaturePyramid: full search on the coarsest level with linearized
// memories, then windows around its candidates level by level down to full resolution.
#pragma once

#include "dtt/defaults.hpp"
#include "dtt/model.hpp"
#include "dtt/pyramid.hpp"

#include <chrono>
#include <memory>
#include <vector>

namespace dtt {

// How templates are searched. Auto runs a model's DTT-OPT cascades (dtt/cascade.hpp) where it
// has them and every other template exhaustively; Exhaustive ignores the cascades (to compare).
enum class MatchMethod { Auto = 0, Exhaustive = 1 };
// All: every wanted object at once (best-match search). FirstMatch: the objects one after the
// other, in `MatchOptions::objects` order (the model's when empty), stopping at the first that
// has a match above the threshold (Mercier et al. 2017's first-match search; with a ranking in
// front, the likeliest object comes first; dtt/rank.hpp matchRanked). Ranked: matched as All;
// the caller lists the objects a ranking kept (rankedObjectSet) and keeps their matches inside
// their regions.
enum class SearchMode { All = 0, FirstMatch = 1, Ranked = 2 };

struct MatchOptions {
  MatchMethod method = MatchMethod::Auto;
  float threshold = defaults::kThreshold;  // percent, on the full-resolution score
  // Gate on the coarser levels, in percent; negative = automatic, 50 + threshold / 2 (90 for a
  // threshold of 80). Coarse scores run higher than fine ones (a coarse cell covers twice the
  // distance), and random clutter scores about 50 % there, so the automatic gate scales between
  // the two as cv::linemod's does. Lower it to trade speed for recall.
  float coarse_threshold = -1.0f;
  // Points below the threshold a position on the finest grid may score and still get its pixel
  // search (the grid misses the best pixel by up to T/2). 10 loses no detection on the tests'
  // real data; smaller is faster (2 halves the refinement work on LM-O clutter).
  float grid_margin = 10.0f;
  // Colour check (dtt/color.hpp): a candidate must agree with the frame's colours at this
  // fraction (0..1) of its template's colour samples, checked before the pixel search; 0 = off.
  // Needs a pyramid built with its colour map (PyramidBuilder::setColorMaps); templates without
  // samples always pass.
  float color_check = defaults::kColorCheck;
  // Calibrated scores (Model::calibration) where the model has them: the threshold applies to
  // them and matches report them. Off = the templates' plain scores.
  bool calibrated = true;
  int max_detections = 0;         // keep the best N after matching (0 = all)
  int threads = defaults::kThreads;  // worker threads (1 = the single-threaded reference)
  std::vector<int> objects;       // object ids to try (empty = all); FirstMatch tries them in this order
  SearchMode search = SearchMode::All;
  // FirstMatch after a ranking (dtt/rank.hpp matchRanked): a match stops the search only once
  // the objects tried hold at least this share (0..1) of the ranking's scores, or every object it
  // lists has been tried; the matches of every object tried are kept. 0 = stop at the first
  // match (the paper's rule). A ranking that is unsure of its first object then also tries the
  // next ones, where a false positive of the wrong object would otherwise end the search.
  float rank_confidence = defaults::kRankConfidence;
  // Regions of the frame (level-0 pixels; empty = the whole frame): only matches that lie in one
  // (inRegion) are searched for and kept. Candidates outside every region are dropped on the
  // coarsest level, so the finer levels cost in proportion to the regions.
  std::vector<cv::Rect2d> regions;
  // Stop at the coarsest level: its candidates at the coarse gate are the matches, placed on that
  // level's grid (T_top * 2^top frame pixels apart, so up to half that off) with their coarse
  // scores (plain, not calibrated); no colour check. The class-agnostic pass of dtt/proposals.hpp.
  bool coarse_only = false;
  // Cascades (MatchMethod::Auto): per window that reaches a cascade's end, only the members that
  // score best there on the coarsest level (by their margin over their coarse gate) go on to the
  // finer levels, at most this many (0..64); 0 = every member's candidates near a passing window.
  // The window's best members are where the object most likely is: far fewer candidates reach
  // the pixel search, which at many templates is most of the time. Every match is scored as
  // exhaustive matching scores it, within a few pixels of one of its matches of the same template
  // (fewer cells scored can leave a peak a neighbour would beat). Which members win a window can
  // depend on members whose footprints a searchArea() pyramid of regions does not cover: there,
  // matches in the regions may differ from the whole frame's (0 keeps them equal). On LM-O it
  // costs AP (docs/DTT.md).
  int cascade_best = defaults::kCascadeBest;

  float coarseGate() const { return coarse_threshold < 0 ? 50.0f + threshold / 2 : coarse_threshold; }
};

// A match's box lies in a region when at least half of the smaller of the two is shared: a
// region from a detector or the object's visible part need not hold the whole object's box.
bool inRegion(const cv::Rect& box, const cv::Rect2d& region);

// The part of a frame of `frame` pixels that matching `model` in `regions` (level-0 pixels)
// reads: every placement of a template whose box may lie in a region, grown by the pyramid's
// filter borders and the candidates' drift from the coarsest level down (and for cascades, run
// under MatchMethod::Auto, by what their other members read), its corner on every level's grid.
// A pyramid of that part (PyramidBuilder::build's `area`) gives the same matches in the regions
// as the whole frame's, at a cost in proportion to the part. The whole frame when `regions` is
// empty or no template can lie in one. `objects` (model ids; empty = all): only their templates.
// Matcher::searchArea is the same from extents computed once.
cv::Rect searchArea(const Model& model, cv::Size frame, const std::vector<cv::Rect2d>& regions,
                    MatchMethod method = MatchMethod::Auto, const std::vector<int>& objects = {});
// What searchArea reads of a model, compact: each template's box and footprint, object by
// object, and the reach the pyramid's parameters and cascades add.
struct SearchExtents {
  struct Box {
    float x, y, w, h;  // the object box relative to the template origin
    float fw, fh;      // the footprint every level must fit, level-0 pixels
    // A cascade member: how far its cascade's stages read beyond its footprint (left, top,
    // right, bottom), when cascades run.
    float cl = 0, ct = 0, cr = 0, cb = 0;
  };
  std::vector<Box> boxes;
  std::vector<size_t> object_begin;  // object i's boxes are [object_begin[i], object_begin[i + 1])
  int border = 0, drift = 0, align = 1;
};
SearchExtents searchExtents(const Model& model);
cv::Rect searchArea(const SearchExtents& extents, cv::Size frame, const std::vector<cv::Rect2d>& regions,
                    MatchMethod method = MatchMethod::Auto, const std::vector<int>& objects = {});

struct MatchTimings {
  double matching_ms = 0;
  // Cascades: windows (coarsest-level cells) that entered each stage index and those it
  // rejected, summed over the cascades run; then the windows that reached a cascade's end.
  std::vector<uint64_t> stage_in, stage_rejected;
  uint64_t windows = 0, windows_passed = 0;
  int objects_tried = 0;  // objects matched (FirstMatch: up to and with the first that passed)

  // Adds another call's cascade counts (the times stay).
  void addCounts(const MatchTimings& o) {
    if (stage_in.size() < o.stage_in.size()) {
      stage_in.resize(o.stage_in.size(), 0);
      stage_rejected.resize(o.stage_in.size(), 0);
    }
    for (size_t i = 0; i < o.stage_in.size(); ++i) {
      stage_in[i] += o.stage_in[i];
      stage_rejected[i] += o.stage_rejected[i];
    }
    windows += o.windows;
    windows_passed += o.windows_passed;
    objects_tried += o.objects_tried;
  }
};

struct PackedTemplates;  // the matcher's copy of the features, in one block (matcher.cpp)

class Matcher {
 public:
  explicit Matcher(std::shared_ptr<const Model> model);

  const Model& model() const { return *model_; }
  std::shared_ptr<const Model> modelPtr() const { return model_; }

  // All matches above the threshold, best first. Matches never wrap round a border: a template
  // is placed only where it fits inside the image. Regions and matches are in the frame's pixels,
  // also for a pyramid of part of the frame (FeaturePyramid::origin), which must then hold the
  // regions' searchArea. Throws std::invalid_argument when the
  // pyramid's parameters do not fit the model's, or when the colour check is on and the pyramid
  // has no colour map.
  std::vector<Match> match(const FeaturePyramid& pyramid, const MatchOptions& options,
                           MatchTimings* timings = nullptr) const;

  // Convenience: builds the pyramid with the model's parameters (and the colour map when the
  // colour check is on), then matches.
  std::vector<Match> detect(const cv::Mat& image, const MatchOptions& options) const;

  // searchArea (above) for this model.
  cv::Rect searchArea(cv::Size frame, const std::vector<cv::Rect2d>& regions, MatchMethod method = MatchMethod::Auto,
                      const std::vector<int>& objects = {}) const {
    return dtt::searchArea(*extents_, frame, regions, method, objects);
  }

  // Score (percent) of template `t` at level `level` with its origin at (x, y); -1 when it does
  // not fit. Scalar reference used by tests and training.
  static float scoreAt(const TemplateLevel& t, const LevelMaps& level, int x, int y);

 private:
  std::vector<Match> firstMatch(const FeaturePyramid& pyramid, const MatchOptions& options, MatchTimings* timings,
                                std::chrono::steady_clock::time_point t0) const;
  std::shared_ptr<const Model> model_;
  std::shared_ptr<const PackedTemplates> packed_;
  std::shared_ptr<const SearchExtents> extents_;
};

}  // namespace dtt
