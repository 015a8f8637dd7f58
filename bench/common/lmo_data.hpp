// Reading the LM-O (BOP) test scene for benchmarks: frames present on disk and their GT boxes.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace dtt::bench {

struct GtInstance {
  int obj_id = 0;
  cv::Rect box;          // bbox_visib
  double visib_fract = 0;
};

struct Frame {
  int image_id = 0;
  std::string path;
  std::vector<GtInstance> gt;
};

// $DTT_DATA, else the build's default (../shared/data). Throws naming where it looked.
std::string dataDir(const std::string& flag_value = "");
// The frames found under lmo/test/000002/rgb, sorted, with their ground truth.
std::vector<Frame> loadLmoScene(const std::string& data_dir);
const char* lmoName(int obj_id);

}  // namespace dtt::bench
