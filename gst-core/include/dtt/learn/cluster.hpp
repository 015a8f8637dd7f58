// DTT-OPT step 1: an object's templates clustered bottom-up by their LINE-2D similarity
// (equation 1 of Rios-Cabrera & Tuytelaars 2013), so that one boosted cascade serves views that
// look alike.
#pragma once

#include "dtt/model.hpp"

#include <vector>

namespace dtt::learn {

struct ClusterOptions {
  int clusters = 12;     // stop merging at this many clusters
  int level = -1;        // pyramid level the similarity is taken on (-1 = the coarsest)
  int shift = 1;         // the best alignment within +-shift pixels of the anchors counts
};

// Similarity (percent) of two template levels by equation 1, both ways averaged: each level's
// features scored on the other's spread over `T`, the anchors `a_anchor`, `b_anchor` (in that
// level's pixels) aligned, best shift within +-shift.
float templateLevelSimilarity(const TemplateLevel& a, cv::Point2f a_anchor, const TemplateLevel& b,
                              cv::Point2f b_anchor, int T, int shift);

// Average-linkage agglomerative clustering of the templates `ids` (of one model) by that
// similarity, until `options.clusters` remain (or fewer when there are fewer templates). Clusters
// are lists of template ids, each sorted, ordered by their first id. Deterministic.
std::vector<std::vector<int>> clusterTemplates(const Model& model, const std::vector<int>& ids,
                                               const ClusterOptions& options = ClusterOptions());

// `count` of the templates `ids` that cover the others (greedy k-centre): the first of `ids`,
// then again and again the template the chosen ones score worst on (each chosen template's
// features on its spread features, as above, best of them), until `count` are chosen or every
// template is. In the order chosen; all of `ids` when there are no more. Deterministic. A few
// of an object's templates that together still find most of its views, coarsely.
std::vector<int> representativeTemplates(const Model& model, const std::vector<int>& ids, int count,
                                         const ClusterOptions& options = ClusterOptions());

}  // namespace dtt::learn
