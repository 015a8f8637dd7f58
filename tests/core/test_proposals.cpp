// Class-agnostic region proposals (dtt/proposals.hpp) and the templates that make them
// (learn::representativeTemplates).
#include "dtt/learn/cluster.hpp"
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/proposals.hpp"

#include "synthetic.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <set>
#include <stdexcept>

namespace {

// The arrow and a ring with a notch, one template each, at known places in a cluttered frame.
std::shared_ptr<dtt::Model> arrowAndRing() {
  auto m = std::make_shared<dtt::Model>(dtt::test::arrowModel(80, {0, 0, 1}, {1, 1, 1}));
  cv::Mat view(140, 140, CV_8UC3, cv::Scalar(150, 150, 150)), mask = cv::Mat::zeros(view.size(), CV_8U);
  cv::circle(view, {70, 70}, 30, cv::Scalar(40, 60, 200), 9, cv::LINE_AA);
  cv::rectangle(view, cv::Rect(88, 64, 16, 12), cv::Scalar(150, 150, 150), cv::FILLED);
  cv::circle(mask, {70, 70}, 35, cv::Scalar(255), cv::FILLED);
  dtt::trainFromImage(*m, m->addObject("ring", "synthetic"), view, mask, dtt::TrainOptions());
  return m;
}

// Both in a cluttered frame; their boxes.
cv::Mat arrowAndRingScene(cv::Rect& arrow, cv::Rect& ring) {
  cv::Mat img = dtt::test::clutter({360, 240}, 5);
  arrow = dtt::test::drawArrow(img, {100, 120}, 0, 1, 80);
  cv::circle(img, {270, 120}, 30, cv::Scalar(40, 60, 200), 9, cv::LINE_AA);
  cv::rectangle(img, cv::Rect(288, 114, 16, 12), cv::Scalar(150, 150, 150), cv::FILLED);
  ring = cv::Rect(270 - 35, 120 - 35, 70, 70);
  return img;
}

}  // namespace

// Two views, each three times: two representatives are one of each, not two copies of the first.
TEST(Representatives, CoverTheViewsBeforeRepeatingOne) {
  dtt::Model m = dtt::test::arrowModel(80, {0, 90, 90}, {1, 1, 1});
  ASSERT_EQ(m.templates.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    m.addTemplate(m.templates[0]);
    m.addTemplate(m.templates[1]);
  }
  // Ids 0, 2, 4 are the 0-degree view, 1, 3, 5 the 90-degree one; the list starts with all of
  // the first view.
  const std::vector<int> ids = {0, 2, 4, 1, 3, 5};
  const std::vector<int> two = dtt::learn::representativeTemplates(m, ids, 2);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0], 0);
  EXPECT_EQ(m.templates[two[1]].rotation, 90.0f);
  // Once both views are chosen every other template is covered whole: still no template twice.
  const std::vector<int> four = dtt::learn::representativeTemplates(m, ids, 4);
  EXPECT_EQ(four, (std::vector<int>{0, 1, 2, 4}));
  // Asking for more than there are gives them all, in their order; none is an error.
  EXPECT_EQ(dtt::learn::representativeTemplates(m, ids, 6), ids);
  EXPECT_EQ(dtt::learn::representativeTemplates(m, ids, 60), ids);
  EXPECT_THROW(dtt::learn::representativeTemplates(m, ids, 0), std::invalid_argument);
  EXPECT_THROW(dtt::learn::representativeTemplates(m, {0, 99}, 1), std::invalid_argument);
}

// A full turn of views: the greedy choice is spread over it, so that every view is nearer a
// chosen one than with the first views of the list.
TEST(Representatives, SpreadOverAFullTurn) {
  const dtt::Model m = dtt::test::arrowModel(80, {0, 345, 15}, {1, 1, 1});
  std::vector<int> ids;
  for (const dtt::Template& t : m.templates) ids.push_back(t.id);
  ASSERT_EQ(ids.size(), 24u);
  const std::vector<int> chosen = dtt::learn::representativeTemplates(m, ids, 4);
  ASSERT_EQ(chosen.size(), 4u);
  EXPECT_EQ(std::set<int>(chosen.begin(), chosen.end()).size(), 4u);
  auto worst = [&](const std::vector<int>& set) {
    float w = 100;
    const int L = m.params.levels() - 1;
    const float s = 1.0f / static_cast<float>(1 << L);
    for (int id : ids) {
      float best = 0;
      for (int c : set)
        best = std::max(best, dtt::learn::templateLevelSimilarity(m.templates[c].levels[L], m.templates[c].anchor * s,
                                                                 m.templates[id].levels[L], m.templates[id].anchor * s,
                                                                 m.params.T[L], 1));
      w = std::min(w, best);
    }
    return w;
  };
  EXPECT_GT(worst(chosen), worst({ids[0], ids[1], ids[2], ids[3]}) + 5);
  // Orientations are taken modulo 180 degrees, so the arrow turned half round looks much like
  // itself (66 % on the coarsest level): every quarter of a half turn has a chosen view.
  std::set<int> quarters;
  for (int c : chosen) quarters.insert(static_cast<int>(m.templates[c].rotation) % 180 / 45);
  EXPECT_EQ(quarters.size(), 4u);
}

// Both objects are proposed where they are, best first, with no two regions overlapping more
// than the suppression allows whatever their objects; the count is capped.
TEST(Proposals, FindEachObjectWhateverItsClass) {
  const auto model = arrowAndRing();
  cv::Rect arrow, ring;
  const cv::Mat img = arrowAndRingScene(arrow, ring);
  dtt::ProposalOptions o;
  o.max_regions = 6;
  const dtt::RegionProposer proposer(*model, o);
  EXPECT_EQ(proposer.model().templates.size(), model->templates.size());  // fewer than asked for: all
  EXPECT_EQ(proposer.sourceTemplates().size(), model->templates.size());
  auto pyr = dtt::buildPyramid(img, model->params);
  const std::vector<dtt::Proposal> got = proposer.propose(*pyr);
  ASSERT_FALSE(got.empty());
  EXPECT_LE(got.size(), 6u);
  bool has_arrow = false, has_ring = false;
  for (size_t i = 0; i < got.size(); ++i) {
    if (i) {
      EXPECT_GE(got[i - 1].score, got[i].score);
    }
    EXPECT_GE(got[i].score, o.threshold);
    has_arrow |= dtt::inRegion(arrow, got[i].box);
    has_ring |= dtt::inRegion(ring, got[i].box);
    for (size_t j = 0; j < i; ++j) EXPECT_LE(dtt::iou(cv::Rect(got[i].box), cv::Rect(got[j].box)), o.overlap + 1e-6);
  }
  EXPECT_TRUE(has_arrow);
  EXPECT_TRUE(has_ring);
  // Two threads propose the same; one region at most when asked.
  const std::vector<dtt::Proposal> two = proposer.propose(*pyr, 2);
  ASSERT_EQ(two.size(), got.size());
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(two[i].box, got[i].box);
  o.max_regions = 1;
  EXPECT_EQ(dtt::RegionProposer(*model, o).propose(*pyr).size(), 1u);
  // A pyramid of part of the frame proposes in that part, in the frame's pixels.
  dtt::PyramidBuilder builder(model->params);
  const cv::Rect left(0, 0, 192, 240);
  o.max_regions = 6;
  bool arrow_in_part = false;
  for (const dtt::Proposal& p : dtt::RegionProposer(*model, o).propose(*builder.build(img, nullptr, cv::Mat(), left))) {
    EXPECT_TRUE((cv::Rect(p.box) & left) == cv::Rect(p.box)) << p.box;
    arrow_in_part |= dtt::inRegion(arrow, p.box);
  }
  EXPECT_TRUE(arrow_in_part);
}

// The coarse pass of all templates: the coarsest level's candidates on its grid, at their
// coarse scores, proposing both objects too.
TEST(Proposals, TheCoarsePassProposesFromTheCoarsestGrid) {
  const auto model = arrowAndRing();
  cv::Rect arrow, ring;
  const cv::Mat img = arrowAndRingScene(arrow, ring);
  auto pyr = dtt::buildPyramid(img, model->params);
  const int top = model->params.levels() - 1;
  const int step = model->params.T[top] << top;  // the coarsest grid in frame pixels
  dtt::MatchOptions mo;
  mo.threshold = 80;
  mo.coarse_only = true;
  const std::vector<dtt::Match> coarse = dtt::Matcher(model).match(*pyr, mo);
  ASSERT_FALSE(coarse.empty());
  double best_arrow = 0;
  for (const dtt::Match& m : coarse) {
    EXPECT_EQ(m.x % step, 0);
    EXPECT_EQ(m.y % step, 0);
    EXPECT_GE(m.score, mo.coarseGate());
    if (m.object_id == 0) best_arrow = std::max(best_arrow, static_cast<double>(dtt::iou(m.box, arrow)));
  }
  // Within half a coarse cell of the arrow: its box overlaps the drawn one.
  EXPECT_GT(best_arrow, 0.5);
  dtt::ProposalOptions o;
  o.templates_per_object = 0;
  o.coarse = true;
  const std::vector<dtt::Proposal> got = dtt::RegionProposer(*model, o).propose(*pyr);
  ASSERT_FALSE(got.empty());
  bool has_arrow = false, has_ring = false;
  for (const dtt::Proposal& p : got) {
    has_arrow |= dtt::inRegion(arrow, p.box);
    has_ring |= dtt::inRegion(ring, p.box);
  }
  EXPECT_TRUE(has_arrow);
  EXPECT_TRUE(has_ring);
}

TEST(Proposals, BadOptionsAndPyramidsAreRefused) {
  const auto model = arrowAndRing();
  auto bad = [&](auto edit) {
    dtt::ProposalOptions o;
    edit(o);
    EXPECT_THROW(dtt::RegionProposer(*model, o), std::invalid_argument);
  };
  bad([](dtt::ProposalOptions& o) { o.templates_per_object = -1; });
  bad([](dtt::ProposalOptions& o) { o.threshold = 101; });
  bad([](dtt::ProposalOptions& o) { o.threshold = std::nanf(""); });
  bad([](dtt::ProposalOptions& o) { o.color_check = -0.1f; });
  bad([](dtt::ProposalOptions& o) { o.max_regions = -1; });
  bad([](dtt::ProposalOptions& o) { o.overlap = 2; });
  const dtt::RegionProposer proposer(*model);
  dtt::Params other = model->params;
  other.T = {4};
  const cv::Mat img = dtt::test::clutter({160, 120}, 3);
  EXPECT_THROW(proposer.propose(*dtt::buildPyramid(img, other)), std::invalid_argument);
  // The colour check needs the colour map.
  dtt::ProposalOptions colour;
  colour.color_check = 0.5f;
  EXPECT_THROW(dtt::RegionProposer(*model, colour).propose(*dtt::buildPyramid(img, model->params)),
               std::invalid_argument);
  // A model without templates proposes nothing.
  dtt::Model empty;
  empty.params = model->params;
  EXPECT_TRUE(dtt::RegionProposer(empty).propose(*dtt::buildPyramid(img, model->params)).empty());
}
