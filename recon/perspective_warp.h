// The plane sweep's warp of the right image into a tile of the left view (internal to recon/):
// what cv::warpPerspective(src, dst, h, size, INTER_LINEAR | WARP_INVERSE_MAP, BORDER_CONSTANT, 0)
// computes on an 8-bit image converted to float, bit for bit, about twice as fast.
//
// Why not OpenCV's: on a float image its warp writes a map of fixed-point coordinates per block and
// then remaps through it with a scalar bilinear loop (~14 ns a pixel on our 2-core machines, three
// quarters of the sweep's time per plane). This one computes the same coordinates four at a time
// and reads the source once per pixel.
//
// Why bit for bit: the sweep's scores, and through them every depth, point and the experiment's
// fixed-seed results, would otherwise change in their last digits. So this follows OpenCV 4.6's
// arithmetic exactly (Debian 12's; imgwarp.cpp's WarpPerspectiveInvoker and remapBilinear):
// - per block of up to 1024 destination pixels (16 rows by 64 columns when the tile is at least 16
//   rows tall) the row's homogeneous start X0 = h00 x + h01 y + h02 (and Y0, W0) at the block's
//   first column x, then per pixel x1 of the block W = 32 / (W0 + h20 x1) (0 where the denominator
//   is 0), X = round((X0 + h00 x1) W), Y likewise, in double, rounded to nearest even;
// - the source pixel (X >> 5, Y >> 5) and the weights of the 1/32-pixel fractions
//   (1 - ay)(1 - ax), (1 - ay) ax, ay (1 - ax), ay ax, in float;
// - the value v00 w0 + v01 w1 + v10 w2 + v11 w3 in float, left to right, no fused multiply-add,
//   with 0 for each neighbour outside the source (BORDER_CONSTANT).
// The file is compiled with -ffp-contract=off for that reason. The oracle test
// (tests/recon/perspective_warp_test) compares it with cv::warpPerspective on random homographies
// and tile sizes, over and across the source's borders: an OpenCV whose warp rounds differently
// fails it.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace scenic {

// The warp of one source into a destination of a given size, row by row (a row's values do not
// depend on the other rows, only on the destination's height through OpenCV's block width).
// src: CV_8UC1 (read as floats: the result is OpenCV's on the image converted to CV_32F), not
// empty, alive while the warp is used; h: the homography from destination to
// source pixels (3 x 3, row-major, as OpenCV's matrix with WARP_INVERSE_MAP), finite; size: the
// destination's, each side >= 1. Throws std::invalid_argument on other input.
class PerspectiveWarp {
 public:
  PerspectiveWarp(const cv::Mat& src, const double h[9], cv::Size size);
  // Destination row y (0 <= y < height, unchecked) into out[0, width).
  void Row(int y, float* out) const;
  cv::Size size() const { return size_; }

 private:
  const std::uint8_t* pixels_;
  int step_, width_, height_;  // the source's; step in bytes
  double h_[9];
  cv::Size size_;
  int block_columns_;
};

// The whole destination: dst is (re)allocated as CV_32FC1 of `size` (not touched on bad input).
void WarpPerspectiveLinear(const cv::Mat& src, const double h[9], cv::Size size, cv::Mat* dst);

// The sweep's window sums on one plane, in one pass: the right image warped into a rectangle of
// the left view row by row, and the sums over each window of a grid of window centres of the
// warped values b, of b^2 and of a b (a: the left image), equal bit for bit to what the sweep
// computed before: cv::warpPerspective, cv::multiply (float) and cv::integral (double), window sum
// = four corners of the integral image (the oracle test computes those).
//
// Why any order of summation gives those bits: both images are 8-bit, so a warped value is
// b = k / 1024 for an integer k <= 255 * 1024 (its weights are multiples of 1/1024 and every
// partial sum fits a float's 24 bits), b^2 = k^2 / 2^20, and the float product a b, rounded or
// not, a multiple of 1/1024 below 2^16. Every sum over a rectangle of up to 2^17 pixels (the
// sweep's tiles have ~2^15) is then an integer number of these units below 2^53, exact in double:
// OpenCV's integral images are exact there, and so are the sums here, taken in 64-bit integers
// (one-cycle adds instead of a chain of double adds) in a ring of 2 radius + 2 integral rows
// instead of three whole integral images. Over 2^17 pixels these stay the exact sums (OpenCV's
// would round).
struct WindowGrid {
  cv::Rect rect;            // the warped rectangle, inside the left image
  int u0 = 0, v0 = 0;       // the first window centre, left image pixels
  int stride = 1, columns = 0, rows = 0, radius = 0;
};
struct WindowPairSums3 {
  double b = 0, bb = 0, ab = 0;
};
// left: CV_8UC1; the warp's size must be the rectangle's, at most 2^26 pixels (64-bit sums). out[j * columns + i] for the centre
// (u0 + i stride, v0 + j stride), j < rows, i < columns; centres whose window leaves the rectangle
// get NaN sums. Throws std::invalid_argument when left is not CV_8UC1, the rectangle is not inside
// it, not the warp's size or over 2^26 pixels, or stride < 1, radius < 0, columns < 0 or rows < 0.
void WarpedWindowSums(const cv::Mat& left, const PerspectiveWarp& warp, const WindowGrid& grid, WindowPairSums3* out);

// ZNCC of a window pair from its sums over n samples, the left window's variance term
// var_a = saa - sa^2 / n given (the sweep computes it once per pixel, not per plane): NaN where
// either window's variance term is at most flat_variance n.
double ZnccFromLeftVariance(double n, double flat_variance, double sa, double var_a, double sb, double sbb, double sab);
// The same for `count` windows, as floats (out[i] = float(ZnccFromLeftVariance(.., sa[i], var_a[i],
// sums[i]..))), four at a time with AVX2: the same IEEE operations per lane (no multiply feeds an
// add, so nothing to fuse), hence the same bits; the oracle test compares the two.
void ZnccRow(double n, double flat_variance, const double* sa, const double* var_a, const WindowPairSums3* sums, int count,
             float* out);

}  // namespace scenic
