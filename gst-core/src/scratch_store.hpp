// Scratch matrices over stores that only grow: frames and pyramid levels of every size reuse the
// same memory, where fresh buffers would cost page faults every frame.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace dtt {

// A `size` matrix of `type` over `store` (grown by a quarter more when too small: sizes vary
// frame to frame). The header does not own the memory; it is valid until the store grows again.
inline cv::Mat viewInStore(std::vector<uint8_t>& store, cv::Size size, int type) {
  const size_t need = static_cast<size_t>(size.area()) * CV_ELEM_SIZE(type) + 64;
  if (store.size() < need) store.resize(need + need / 4);
  return cv::Mat(size, type, store.data());
}

}  // namespace dtt
