// GrayImage and OpenCV's cv::Mat, both ways (internal to recon/: the interface stays free of
// OpenCV types). One place for the wrap every matcher, the rectification and the checks use.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "recon/gray_image.h"

namespace scenic::opencv {

// A cv::Mat header over the image's pixels (no copy; valid while the image lives, not written to).
inline cv::Mat AsMat(const GrayImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
}

// A copy of a continuous 8-bit single-channel matrix.
inline GrayImage ToGray(const cv::Mat& image) {
  return {image.cols, image.rows, std::vector<std::uint8_t>(image.datastart, image.dataend)};
}

}  // namespace scenic::opencv
