// Area-averaging downscale of an 8-bit, 3-channel image, as cv::resize(INTER_AREA) computes it.
#pragma once

#include <opencv2/core.hpp>

namespace dtt {

// dst = cv::resize(src, size, INTER_AREA), bit for bit. Ranking crops need exactly the pixels
// the training script's cv2.resize gave; OpenCV's general (non-integer ratio) area path costs
// as much as a small network's forward pass, so a reduction wider than `size` in both axes by a
// non-integer ratio runs here with the same arithmetic in the same order, four lanes at a time.
// Other cases (enlargement, integer ratios, other types) go to cv::resize.
void resizeArea8UC3(const cv::Mat& src, cv::Size size, cv::Mat& dst);

}  // namespace dtt
