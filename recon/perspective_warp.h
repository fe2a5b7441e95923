// The plane sweep's warp of the right image into a tile of the left view (internal to recon/):
// what cv::warpPerspective(src, dst, h, size, INTER_LINEAR | WARP_INVERSE_MAP, BORDER_CONSTANT, 0)
// computes on a single-channel float image, bit for bit, about twice as fast.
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

#include <opencv2/core.hpp>

namespace scenic {

// src: CV_32FC1, not empty; h: the homography from destination to source pixels (3 x 3, row-major,
// as OpenCV's matrix with WARP_INVERSE_MAP); size: the destination's, each side >= 1. dst is
// (re)allocated as CV_32FC1 of that size. Throws std::invalid_argument on other input.
void WarpPerspectiveLinear(const cv::Mat& src, const double h[9], cv::Size size, cv::Mat* dst);

}  // namespace scenic
