// Parameters of the preprocessing pyramid, shared by training and matching (stored in the model).
#pragma once

#include <string>
#include <vector>

namespace dtt {

struct Params {
  // Gradient magnitude (Sobel, L2) below which a pixel gets no orientation.
  float weak_threshold = 10.0f;
  // Gradient magnitude a pixel needs to become a template feature.
  float strong_threshold = 55.0f;
  // 3x3 majority vote: how many of the 9 neighbours must share the orientation (1..9).
  int vote_min = 5;
  // Gaussian blur kernel applied before the gradients (odd, 0 or 1 = none).
  int blur_ksize = 5;
  // Spreading size T per pyramid level; its size is the number of levels (1..4). Level 0 first.
  std::vector<int> T = {4, 8};

  int levels() const { return static_cast<int>(T.size()); }
  // The spreading list as text, "5,8,8" (tools' --pyramid, dttgradient's spreading): parsing
  // allows spaces around the numbers and fails, leaving `T` untouched, on anything else.
  static bool parseSpreading(const std::string& text, std::vector<int>& T);
  std::string spreadingText() const;
  // Empty when valid; otherwise a sentence saying what is wrong.
  std::string validate() const;
  bool sameMaps(const Params& o) const {
    return weak_threshold == o.weak_threshold && vote_min == o.vote_min &&
           blur_ksize == o.blur_ksize && T == o.T;
  }
};

}  // namespace dtt
