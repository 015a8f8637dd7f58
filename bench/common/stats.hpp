// Small helpers the benches share: medians and comma lists.
#pragma once

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

namespace dtt::bench {

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

// "1000,3000" -> {1000, 3000}; throws std::invalid_argument on a bad entry.
inline std::vector<int> parseCounts(const std::string& s) {
  std::vector<int> v;
  std::stringstream in(s);
  std::string p;
  while (std::getline(in, p, ',')) v.push_back(std::stoi(p));
  return v;
}

}  // namespace dtt::bench
