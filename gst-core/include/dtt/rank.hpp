// Object ranking before matching (Mercier et al., WACV 2017): a small CNN looks at a crop around
// a region and scores how likely each object is there, so that matching tries the objects best
// first and can stop at the first that passes. The network (ONNX, run by cv::dnn) maps a crop to
// an embedding; each object has a prototype, and an object's score is the softmax over the
// objects of scale * cos(embedding, prototype). An object added later needs only a prototype.
#pragma once

#include "dtt/matcher.hpp"
#include "dtt/model.hpp"

#include <opencv2/core.hpp>

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace dtt {

// Thrown by RankerDescription::load and Ranker: what() names the file and what is wrong.
class RankerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The ranker descriptor (a JSON file, "format": "dtt-ranker", version 1), next to its network.
struct RankerDescription {
  std::string path;          // the descriptor file
  std::string network;       // the ONNX file, resolved against the descriptor's folder
  int input_size = 96;       // square input, pixels
  bool rgb = true;           // channel order the network wants
  cv::Scalar mean, stddev;   // per channel of the network's order, on 0..1 values
  double context = 1.5;      // crop side over the region's longer side
  double scale = 16;         // softmax temperature of the cosine scores
  int embedding = 0;         // embedding length
  std::vector<std::string> objects;
  cv::Mat prototypes;        // CV_32F, one unit row per object

  static RankerDescription load(const std::string& path);
  // The same from the file's text; `path` names it in errors and resolves "network".
  static RankerDescription parse(const std::string& text, const std::string& path);
};

struct ObjectScore {
  std::string object;
  float score = 0;  // softmax probability over the objects ranked, 0..1
};

// The network's input crop: the square of side round(max(w, h) * context) centred on the box,
// padded by replicating the border where it leaves the image, resized to size x size by area.
// Training cuts its composites with the same function (tools/dtt-rank-train), so this is part
// of the model. Colour (BGR) or grey input; the crop is BGR.
cv::Mat rankingCrop(const cv::Mat& image, const cv::Rect2d& box, double context, int size);

// One ranking as the matcher reads it: a region (empty = the whole frame) and its objects, best
// first. dttrank writes them as ranking metas; dtt-detect --rank makes one for the whole frame.
struct RegionRanking {
  cv::Rect2d box;  // empty: the whole frame
  std::vector<ObjectScore> objects;
  bool wholeFrame() const { return box.width <= 0 || box.height <= 0; }
};

// Keeps the best `top_k` objects (0 = all) scoring at least `min_score`.
void trimRanking(std::vector<ObjectScore>& objects, int top_k, double min_score);

// The order first-match search tries the objects in (model ids): a whole-frame ranking decides
// alone, else each object's best score over the regions. Objects no ranking lists follow in
// their own order (`wanted`, else the model's); only wanted objects (empty = all) count.
// Empty when there is no ranking.
std::vector<int> rankedObjectOrder(const std::vector<RegionRanking>& rankings, const Model& model,
                                   const std::vector<int>& wanted);
// Ranked search: the objects some ranking lists (model ids, wanted only), to be matched.
std::vector<int> rankedObjectSet(const std::vector<RegionRanking>& rankings, const Model& model,
                                 const std::vector<int>& wanted);
// Ranked search: keeps the matches whose object a ranking lists for a region the match lies in
// (inRegion, dtt/matcher.hpp; a whole-frame ranking holds every match).
std::vector<Match> keepRankedMatches(const std::vector<Match>& matches, const std::vector<RegionRanking>& rankings,
                                     const Model& model);

// Matching as `opt.search` says, following the rankings (the one place dttmatch, dtt-detect and
// the benchmark share):
// - All, or no ranking: the matcher as it is (FirstMatch then in `opt.objects` order);
// - FirstMatch with a whole-frame ranking: its order over the whole frame; with region rankings
//   only: each region on its own, its objects in its order, stopping in that region at the first
//   with a match there (the matches of all regions together, duplicates once); with
//   opt.rank_confidence, at the first match once the objects tried hold that share of the
//   ranking's scores;
// - Ranked: the listed objects, each only in the regions that list it.
// `timings` sums the calls (objects_tried counts every object tried in every region).
std::vector<Match> matchRanked(const Matcher& matcher, const FeaturePyramid& pyramid, const MatchOptions& opt,
                               const std::vector<RegionRanking>& rankings, MatchTimings* timings = nullptr);

// Where matchRanked takes its maps from: a pyramid of the frame that covers at least `area`
// (frame pixels; searchArea of what is matched next).
using PyramidSource = std::function<std::shared_ptr<const FeaturePyramid>(const cv::Rect& area)>;
// The same, asking `source` for the maps of each search: one object at a time in first-match
// (its own templates' searchArea in the region, smaller for a small object than all templates'),
// all it matches otherwise. The same matches as with the whole frame's pyramid.
std::vector<Match> matchRanked(const Matcher& matcher, const PyramidSource& source, cv::Size frame,
                               const MatchOptions& opt, const std::vector<RegionRanking>& rankings,
                               MatchTimings* timings = nullptr);
// A PyramidSource that builds with `builder` from `image` (and `color`: PyramidBuilder::build),
// keeping its last pyramid while that covers the areas asked for, else building the union of
// the two. `timings` (optional) sums the builds.
PyramidSource buildingSource(PyramidBuilder& builder, const cv::Mat& image, const cv::Mat& color = cv::Mat(),
                             PyramidTimings* timings = nullptr);
// The part of a frame of `frame` pixels that matchRanked with these options and rankings reads
// (searchArea of the regions it searches, all objects): a pyramid of that part only
// (PyramidBuilder::build's `area`) gives the same matches as the whole frame's.
cv::Rect rankedSearchArea(const Matcher& matcher, cv::Size frame, const MatchOptions& opt,
                          const std::vector<RegionRanking>& rankings);

class Ranker {
 public:
  // Loads the descriptor and its network. Throws RankerError naming the file.
  explicit Ranker(const std::string& descriptor_path);
  ~Ranker();
  Ranker(const Ranker&) = delete;
  Ranker& operator=(const Ranker&) = delete;

  const RankerDescription& description() const { return desc_; }

  // Un-normalised embeddings (one CV_32F row per crop) of crops already cut by rankingCrop.
  cv::Mat embed(const std::vector<cv::Mat>& crops) const;
  // Scores of `objects` (names; empty = every object the ranker knows) for each crop, best first.
  // Objects the ranker has no prototype for are left out.
  std::vector<std::vector<ObjectScore>> score(const std::vector<cv::Mat>& crops,
                                              const std::vector<std::string>& objects = {}) const;
  // One region of a frame; box = the whole frame when empty (context 1 then).
  std::vector<ObjectScore> rank(const cv::Mat& image, const cv::Rect2d& box,
                                const std::vector<std::string>& objects = {}) const;
  // The same for many regions, in one network call.
  std::vector<std::vector<ObjectScore>> rank(const cv::Mat& image, const std::vector<cv::Rect2d>& boxes,
                                             const std::vector<std::string>& objects = {}) const;

 private:
  RankerDescription desc_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dtt
