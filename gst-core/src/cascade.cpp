#include "dtt/cascade.hpp"

#include "dtt/model.hpp"

#include <cmath>
#include <set>

namespace dtt {

cv::Point anchorCells(const Template& t, const Params& params) {
  const int L = params.levels() - 1;
  const double s = static_cast<double>(1 << L) * params.T[L];
  return {static_cast<int>(std::lround(t.anchor.x / s)), static_cast<int>(std::lround(t.anchor.y / s))};
}

std::string validateCascades(const Model& m) {
  const size_t levels = m.params.T.size();
  for (size_t c = 0; c < m.cascades.size(); ++c) {
    const Cascade& k = m.cascades[c];
    const std::string where = "cascade " + std::to_string(c) + ": ";
    if (k.object_id < 0 || k.object_id >= static_cast<int>(m.objects.size()))
      return where + "object " + std::to_string(k.object_id) + " does not exist";
    if (k.members.empty()) return where + "it has no templates";
    if (k.stages.empty()) return where + "it has no stages";
    std::set<int> members;
    for (int id : k.members) {
      if (id < 0 || id >= static_cast<int>(m.templates.size()))
        return where + "template " + std::to_string(id) + " does not exist";
      if (m.templates[id].object_id != k.object_id)
        return where + "template " + std::to_string(id) + " belongs to another object";
      if (m.templates[id].levels.size() != levels)
        return where + "template " + std::to_string(id) + " lacks the model's pyramid levels";
      if (!members.insert(id).second) return where + "template " + std::to_string(id) + " is listed twice";
    }
    for (size_t s = 0; s < k.stages.size(); ++s) {
      const CascadeStage& st = k.stages[s];
      const std::string at = where + "stage " + std::to_string(s) + ": ";
      if (!members.count(st.template_id)) return at + "template " + std::to_string(st.template_id) + " is not a member";
      if (m.templates[st.template_id].levels.back().features.empty()) return at + "its template has no coarse features";
      if (!(st.tau >= 0 && st.tau <= 100)) return at + "tau must be 0..100";
      if (!(st.alpha > 0 && std::isfinite(st.alpha))) return at + "alpha must be positive";
      if (!std::isfinite(st.reject)) return at + "the rejection threshold is not a number";
    }
  }
  return {};
}

}  // namespace dtt
