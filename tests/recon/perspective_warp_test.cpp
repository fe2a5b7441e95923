// The sweep's warp against its oracle, cv::warpPerspective (INTER_LINEAR | WARP_INVERSE_MAP,
// BORDER_CONSTANT 0) on float images: equal bit for bit (perspective_warp.h says why it must be).
#include "recon/perspective_warp.h"

#include <cmath>
#include <cstring>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace scenic {
namespace {

cv::Mat RandomImage(int width, int height, std::mt19937* rng) {
  cv::Mat image(height, width, CV_32F);
  std::uniform_int_distribution<int> gray(0, 255);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) image.at<float>(y, x) = float(gray(*rng));
  return image;
}

cv::Mat OpenCvWarp(const cv::Mat& src, const double h[9], cv::Size size) {
  cv::Mat dst;
  cv::warpPerspective(src, dst, cv::Mat(3, 3, CV_64F, const_cast<double*>(h)), size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_CONSTANT, 0);
  return dst;
}

// Pixels whose bits differ (so -0 against +0 and any last-bit rounding count).
int DifferingPixels(const cv::Mat& a, const cv::Mat& b) {
  int differing = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) differing += std::memcmp(&a.at<float>(y, x), &b.at<float>(y, x), sizeof(float)) != 0;
  return differing;
}

// Random homographies about a 640 x 480 source: shifts that put the tile over, across and beyond the
// source's borders, scale and shear up to 30 %, perspective up to 2e-3 per pixel (a tile seen at a
// slant), and tile sizes from one pixel to above OpenCV's 65,536-pixel stripe (its parallel split).
TEST(PerspectiveWarpTest, EqualsOpenCvBitForBitOnRandomHomographiesAndTileSizes) {
  std::mt19937 rng(7);
  const cv::Mat src = RandomImage(640, 480, &rng);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::uniform_int_distribution<int> side(1, 320);
  long pixels = 0, clipped = 0;
  for (int c = 0; c < 600; ++c) {
    const cv::Size size(side(rng), side(rng));
    const double h[9] = {1 + 0.3 * unit(rng), 0.3 * unit(rng),     360 * unit(rng) + 250,
                         0.3 * unit(rng),     1 + 0.3 * unit(rng), 280 * unit(rng) + 200,
                         2e-3 * unit(rng),    2e-3 * unit(rng),    1 + 0.2 * unit(rng)};
    cv::Mat ours;
    WarpPerspectiveLinear(src, h, size, &ours);
    const cv::Mat theirs = OpenCvWarp(src, h, size);
    ASSERT_EQ(ours.type(), CV_32FC1);
    ASSERT_EQ(ours.size(), size);
    ASSERT_EQ(DifferingPixels(ours, theirs), 0) << "case " << c << ", " << size.width << " x " << size.height;
    pixels += long(size.area());
    for (int y = 0; y < theirs.rows; ++y)
      for (int x = 0; x < theirs.cols; ++x) clipped += theirs.at<float>(y, x) == 0;
  }
  // The cases do cover the borders: a share of the pixels falls outside the source (value 0; the
  // source itself has ~1/256 zeros).
  EXPECT_GT(double(clipped) / double(pixels), 0.05);
}

// A source that is a view into a larger image (the row step is not its width), fractional
// coordinates half-way between pixels (rounding ties), and a homography with a zero denominator
// column (W = 0: OpenCV's coordinate 0).
TEST(PerspectiveWarpTest, EqualsOpenCvOnAStridedSourceTiesAndAZeroDenominator) {
  std::mt19937 rng(3);
  const cv::Mat big = RandomImage(300, 200, &rng);
  const cv::Mat view = big(cv::Range(20, 180), cv::Range(30, 250));
  ASSERT_FALSE(view.isContinuous());
  const double half[9] = {1, 0, 10 + 1.0 / 64, 0, 1, 5 + 3.0 / 64, 0, 0, 1};  // 1/64: ties at 1/32 steps
  const double slope[9] = {0.5, 0, 3, 0, 0.5, 2, 0, 0, 1};
  const double zero_w[9] = {1, 0, 0, 0, 1, 0, -0.01, 0, 1};  // W = 0 at column 100
  for (const double* h : {half, slope, zero_w}) {
    for (const cv::Size size : {cv::Size(217, 131), cv::Size(7, 3), cv::Size(1, 1), cv::Size(1030, 2)}) {
      cv::Mat ours;
      WarpPerspectiveLinear(view, h, size, &ours);
      EXPECT_EQ(DifferingPixels(ours, OpenCvWarp(view, h, size)), 0) << size.width << " x " << size.height;
    }
  }
}

// The hand-computed case: a shift by (0.5, 0.25) pixel of a 2 x 2 ramp gives the bilinear mean.
TEST(PerspectiveWarpTest, HandComputedBilinearValue) {
  cv::Mat src = (cv::Mat_<float>(2, 2) << 0, 32, 64, 96);
  const double h[9] = {1, 0, 0.5, 0, 1, 0.25, 0, 0, 1};
  cv::Mat out;
  WarpPerspectiveLinear(src, h, cv::Size(1, 1), &out);
  // (0.75 * (0.5 * 0 + 0.5 * 32) + 0.25 * (0.5 * 64 + 0.5 * 96)) = 12 + 20
  EXPECT_EQ(out.at<float>(0, 0), 32.0f);
}

TEST(PerspectiveWarpTest, RefusesBadInputAndLeavesTheDestinationAlone) {
  const cv::Mat gray8(4, 4, CV_8UC1, cv::Scalar(1));
  const cv::Mat src(4, 4, CV_32FC1, cv::Scalar(1));
  const double h[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double nan_h[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  nan_h[4] = NAN;
  cv::Mat dst(2, 2, CV_32FC1, cv::Scalar(7));
  EXPECT_THROW(WarpPerspectiveLinear(gray8, h, cv::Size(2, 2), &dst), std::invalid_argument);
  EXPECT_THROW(WarpPerspectiveLinear(cv::Mat(), h, cv::Size(2, 2), &dst), std::invalid_argument);
  EXPECT_THROW(WarpPerspectiveLinear(src, h, cv::Size(0, 2), &dst), std::invalid_argument);
  EXPECT_THROW(WarpPerspectiveLinear(src, nan_h, cv::Size(2, 2), &dst), std::invalid_argument);
  EXPECT_EQ(dst.at<float>(1, 1), 7.0f);
}

}  // namespace
}  // namespace scenic
