// Colour gradients and orientation quantization (LINE-2D, Hinterstoisser et al. 2012).
#pragma once

#include <opencv2/core.hpp>

namespace dtt {

// Sobel gradients on each channel of an 8-bit GRAY or BGR image; per pixel the channel with the
// largest magnitude wins. Returns CV_32F magnitude and CV_8U orientation bin (0..7 over 0-180 deg).
void computeGradients(const cv::Mat& image, int blur_ksize, cv::Mat& magnitude, cv::Mat& bins);

// Quantizes to a CV_8U bitmask (1 << bin, 0 = no orientation): pixels under `weak_threshold`
// are dropped, then a 3x3 majority vote keeps the dominant bin when `vote_min` neighbours share it.
void quantize(const cv::Mat& magnitude, const cv::Mat& bins, float weak_threshold, int vote_min,
              cv::Mat& quantized);

// Both steps at once; optional magnitude output for feature selection.
void quantizedOrientations(const cv::Mat& image, int blur_ksize, float weak_threshold,
                           int vote_min, cv::Mat& quantized, cv::Mat* magnitude = nullptr);

// OR of the quantized bitmasks over a TxT window centred on each pixel.
void spread(const cv::Mat& quantized, int T, cv::Mat& spread_out);

}  // namespace dtt
