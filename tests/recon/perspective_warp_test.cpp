// The sweep's warp against its oracle, cv::warpPerspective (INTER_LINEAR | WARP_INVERSE_MAP,
// BORDER_CONSTANT 0) on float images: equal bit for bit (perspective_warp.h says why it must be).
#include "recon/perspective_warp.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace scenic {
namespace {

cv::Mat RandomImage(int width, int height, std::mt19937* rng) {
  cv::Mat image(height, width, CV_8U);
  std::uniform_int_distribution<int> gray(0, 255);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) image.at<std::uint8_t>(y, x) = std::uint8_t(gray(*rng));
  return image;
}

// The sweep's former warp: the 8-bit image converted to float, then OpenCV's warp.
cv::Mat OpenCvWarp(const cv::Mat& src8, const double h[9], cv::Size size) {
  cv::Mat src, dst;
  src8.convertTo(src, CV_32F);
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
  cv::Mat src = (cv::Mat_<std::uint8_t>(2, 2) << 0, 32, 64, 96);
  const double h[9] = {1, 0, 0.5, 0, 1, 0.25, 0, 0, 1};
  cv::Mat out;
  WarpPerspectiveLinear(src, h, cv::Size(1, 1), &out);
  // (0.75 * (0.5 * 0 + 0.5 * 32) + 0.25 * (0.5 * 64 + 0.5 * 96)) = 12 + 20
  EXPECT_EQ(out.at<float>(0, 0), 32.0f);
}

// The oracle of WarpedWindowSums: the sweep's former per-plane work, OpenCV throughout.
std::vector<WindowPairSums3> ReferenceWindowSums(const cv::Mat& left8, const cv::Mat& right8, const double h[9],
                                                 const WindowGrid& g) {
  cv::Mat left_rect, product, sum, sq, cross;
  left8(g.rect).convertTo(left_rect, CV_32F);
  const cv::Mat warped = OpenCvWarp(right8, h, g.rect.size());
  cv::multiply(left_rect, warped, product);
  cv::integral(warped, sum, sq, CV_64F, CV_64F);
  cv::integral(product, cross, CV_64F);
  const auto window = [](const cv::Mat& integral, int x0, int y0, int x1, int y1) {  // inclusive
    return integral.at<double>(y1 + 1, x1 + 1) - integral.at<double>(y1 + 1, x0) - integral.at<double>(y0, x1 + 1) +
           integral.at<double>(y0, x0);
  };
  std::vector<WindowPairSums3> out(std::size_t(g.columns) * std::size_t(g.rows), {NAN, NAN, NAN});
  for (int j = 0; j < g.rows; ++j)
    for (int i = 0; i < g.columns; ++i) {
      const int a = g.u0 + i * g.stride - g.radius - g.rect.x, b = g.v0 + j * g.stride - g.radius - g.rect.y;
      const int c = a + 2 * g.radius, d = b + 2 * g.radius;
      if (a < 0 || b < 0 || c >= g.rect.width || d >= g.rect.height) continue;
      out[std::size_t(j) * std::size_t(g.columns) + std::size_t(i)] = {window(sum, a, b, c, d), window(sq, a, b, c, d),
                                                                      window(cross, a, b, c, d)};
    }
  return out;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// Random rectangles of a 640 x 480 left image (whole and clipped windows at the rectangle's edges),
// random grids (strides 1-6, radii 0-9, first centres outside and inside), random homographies.
TEST(PerspectiveWarpTest, WindowSumsEqualOpenCvsWarpMultiplyAndIntegralsBitForBit) {
  std::mt19937 rng(11);
  const cv::Mat left = RandomImage(640, 480, &rng), right = RandomImage(640, 480, &rng);
  std::uniform_real_distribution<double> unit(-1, 1);
  long windows = 0;
  for (int c = 0; c < 300; ++c) {
    WindowGrid g;
    g.rect.x = int(rng() % 400);
    g.rect.y = int(rng() % 300);
    g.rect.width = 1 + int(rng() % std::uint32_t(std::min(240, 640 - g.rect.x)));
    g.rect.height = 1 + int(rng() % std::uint32_t(std::min(180, 480 - g.rect.y)));
    g.stride = 1 + int(rng() % 6);
    g.radius = int(rng() % 10);
    g.u0 = g.rect.x + int(rng() % 12) - 4;
    g.v0 = g.rect.y + int(rng() % 12) - 4;
    g.columns = g.rect.width / g.stride + 2;
    g.rows = g.rect.height / g.stride + 2;
    const double h[9] = {1 + 0.2 * unit(rng), 0.2 * unit(rng), 60 * unit(rng) + 20, 0.2 * unit(rng), 1 + 0.2 * unit(rng),
                         40 * unit(rng) + 10, 5e-4 * unit(rng), 5e-4 * unit(rng), 1 + 0.1 * unit(rng)};
    std::vector<WindowPairSums3> ours(std::size_t(g.columns) * std::size_t(g.rows));
    WarpedWindowSums(left, PerspectiveWarp(right, h, g.rect.size()), g, ours.data());
    const std::vector<WindowPairSums3> theirs = ReferenceWindowSums(left, right, h, g);
    for (std::size_t k = 0; k < ours.size(); ++k) {
      ASSERT_TRUE(SameBits(ours[k].b, theirs[k].b) && SameBits(ours[k].bb, theirs[k].bb) && SameBits(ours[k].ab, theirs[k].ab))
          << "case " << c << ", window " << k << ": " << ours[k].b << " " << theirs[k].b << ", " << ours[k].ab << " "
          << theirs[k].ab;
      windows += !std::isnan(theirs[k].b);
    }
  }
  EXPECT_GT(windows, 100000);  // the cases did sum windows, not only refuse them
}

// The exactness bound at its worst: white images (every b^2 at its largest) and one window of
// 361 x 361 pixels (just under 2^17), a sub-pixel shift so that every value is interpolated.
TEST(PerspectiveWarpTest, WindowSumsEqualOpenCvAtTheExactnessBound) {
  std::mt19937 rng(5);
  const cv::Mat left = RandomImage(640, 480, &rng), right(480, 640, CV_8U, cv::Scalar(255));
  const double h[9] = {1, 0, 10.3, 0, 1, 20.7, 0, 0, 1};
  const WindowGrid g{cv::Rect(100, 50, 361, 361), 280, 230, 1, 1, 1, 180};
  WindowPairSums3 ours;
  WarpedWindowSums(left, PerspectiveWarp(right, h, g.rect.size()), g, &ours);
  const WindowPairSums3 theirs = ReferenceWindowSums(left, right, h, g)[0];
  EXPECT_TRUE(SameBits(ours.b, theirs.b) && SameBits(ours.bb, theirs.bb) && SameBits(ours.ab, theirs.ab));
  EXPECT_EQ(ours.b, 255.0 * 361 * 361);
  EXPECT_EQ(ours.bb, 255.0 * 255.0 * 361 * 361);
}

// One window by hand: a 3 x 3 window (radius 1) of the identity warp of a ramp b = x + 10 y over a
// constant left image a = 2: sums 9 (x + 10 y) at the centre, sum of squares, and 2 sum b.
TEST(PerspectiveWarpTest, WindowSumsHandComputed) {
  cv::Mat right(5, 5, CV_8U), left(5, 5, CV_8U, cv::Scalar(2));
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 5; ++x) right.at<std::uint8_t>(y, x) = std::uint8_t(x + 10 * y);
  const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  WindowGrid g{cv::Rect(0, 0, 5, 5), 2, 2, 1, 1, 1, 1};
  WindowPairSums3 out;
  WarpedWindowSums(left, PerspectiveWarp(right, identity, cv::Size(5, 5)), g, &out);
  double bb = 0;
  for (int y = 1; y <= 3; ++y)
    for (int x = 1; x <= 3; ++x) bb += double(x + 10 * y) * (x + 10 * y);
  EXPECT_EQ(out.b, 9 * 22.0);
  EXPECT_EQ(out.bb, bb);
  EXPECT_EQ(out.ab, 2 * 9 * 22.0);
  g.u0 = 0;  // a window leaving the rectangle: NaN
  WarpedWindowSums(left, PerspectiveWarp(right, identity, cv::Size(5, 5)), g, &out);
  EXPECT_TRUE(std::isnan(out.b) && std::isnan(out.bb) && std::isnan(out.ab));
  EXPECT_THROW(WarpedWindowSums(left, PerspectiveWarp(right, identity, cv::Size(4, 5)), g, &out), std::invalid_argument);
  g.rect = cv::Rect(1, 0, 5, 5);  // beyond the left image
  EXPECT_THROW(WarpedWindowSums(left, PerspectiveWarp(right, identity, cv::Size(5, 5)), g, &out), std::invalid_argument);
}

// ZNCC by hand: windows a = (1, 2, 3) against b = 2 a + 1 (correlation 1) and against b = -a (-1);
// a flat right window (NaN).
TEST(PerspectiveWarpTest, ZnccFromLeftVarianceHandComputed) {
  const double n = 3, sa = 6, saa = 14, var_a = saa - sa * sa / n;  // 2
  EXPECT_DOUBLE_EQ(ZnccFromLeftVariance(n, 1e-6, sa, var_a, 15, 83, 34), 1.0);    // b = 3, 5, 7
  EXPECT_DOUBLE_EQ(ZnccFromLeftVariance(n, 1e-6, sa, var_a, -6, 14, -14), -1.0);  // b = -1, -2, -3
  EXPECT_TRUE(std::isnan(ZnccFromLeftVariance(n, 1e-6, sa, var_a, 12, 48, 24)));  // b = 4, 4, 4
}

// The four-at-a-time ZnccRow against the scalar function, bit for bit, on random sums of real
// windows (some flat on either side, some NaN: windows leaving the rectangle), every row length
// from 0 to 13 (the scalar tail).
TEST(PerspectiveWarpTest, ZnccRowEqualsTheScalarZnccBitForBit) {
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> gray(0, 255), coin(0, 9);
  const double n = 9;
  for (int c = 0; c < 2000; ++c) {
    const int count = c % 14;
    std::vector<double> sa(static_cast<std::size_t>(count)), var_a(static_cast<std::size_t>(count));
    std::vector<WindowPairSums3> sums(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i) {
      double s = 0, ss = 0, b = 0, bb = 0, ab = 0;
      const int flat = coin(rng);  // 0: the left window flat, 1: the right one, 2: NaN sums
      const int a0 = gray(rng), b0 = gray(rng);
      for (int k = 0; k < 9; ++k) {
        const double a = flat == 0 ? a0 : gray(rng), v = flat == 1 ? b0 : gray(rng) + gray(rng) / 1024.0;
        s += a, ss += a * a, b += v, bb += v * v, ab += a * v;
      }
      sa[std::size_t(i)] = s;
      var_a[std::size_t(i)] = ss - s * s / n;
      sums[std::size_t(i)] = flat == 2 ? WindowPairSums3{NAN, NAN, NAN} : WindowPairSums3{b, bb, ab};
    }
    std::vector<float> row(static_cast<std::size_t>(count));
    ZnccRow(n, 1e-6, sa.data(), var_a.data(), sums.data(), count, row.data());
    for (int i = 0; i < count; ++i) {
      const std::size_t k = std::size_t(i);
      const float scalar = float(ZnccFromLeftVariance(n, 1e-6, sa[k], var_a[k], sums[k].b, sums[k].bb, sums[k].ab));
      ASSERT_TRUE(std::memcmp(&scalar, &row[k], sizeof(float)) == 0 || (std::isnan(scalar) && std::isnan(row[k])))
          << "case " << c << ", window " << i << ": " << scalar << " vs " << row[k];
    }
  }
}

TEST(PerspectiveWarpTest, RefusesBadInputAndLeavesTheDestinationAlone) {
  const cv::Mat gray_float(4, 4, CV_32FC1, cv::Scalar(1));
  const cv::Mat src(4, 4, CV_8UC1, cv::Scalar(1));
  const double h[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double nan_h[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  nan_h[4] = NAN;
  cv::Mat dst(2, 2, CV_32FC1, cv::Scalar(7));
  EXPECT_THROW(WarpPerspectiveLinear(gray_float, h, cv::Size(2, 2), &dst), std::invalid_argument);
  EXPECT_THROW(WarpPerspectiveLinear(cv::Mat(), h, cv::Size(2, 2), &dst), std::invalid_argument);
  EXPECT_THROW(WarpPerspectiveLinear(src, h, cv::Size(0, 2), &dst), std::invalid_argument);
  EXPECT_THROW(WarpPerspectiveLinear(src, nan_h, cv::Size(2, 2), &dst), std::invalid_argument);
  EXPECT_EQ(dst.at<float>(1, 1), 7.0f);
}

}  // namespace
}  // namespace scenic
