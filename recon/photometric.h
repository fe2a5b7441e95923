// The photometric check of a match: zero-mean normalised cross-correlation of the two patches
// around it. A match can pass the matcher's own consistency checks (forward-backward, left-right)
// and still be wrong: both directions agree on the same wrong texture, or smoothness carried a
// neighbour's disparity into a pixel the other view does not see (measured on verged pairs, issue
// 13). On a wrong match the patches are unrelated and the correlation is near 0.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace scenic {

struct GrayImage;

// ZNCC of the (2 radius + 1)^2 patches of `a` around `pa` and of `b` around `pb` (bilinear
// samples), in [-1, 1]; NaN when a patch leaves its image or either patch is flat (variance under
// 1e-6 gray levels^2), where the correlation means nothing.
double PatchZncc(const GrayImage& a, const Eigen::Vector2d& pa, const GrayImage& b, const Eigen::Vector2d& pb, int radius);

// Whether a match is the only place on its epipolar line where the patches correlate: the
// photometric check cannot see a repetitive texture, where the patch one or two periods along the
// line correlates as well as the true one. Measured on the chessboard rig of the real-pairs test
// (issue 13): 10.5 % of the points on the board were gross errors, all one or two periods (60-130
// px) off along the epipolar line, all beyond 4 sigma of their covariance; SGBM's uniqueness ratio
// (even at 50 %) and a larger block did not remove them, since semi-global smoothing shifts whole
// regions coherently. In the rectified pair (rows are epipolar lines), the left patch at `left`
// is correlated with the right patch at every whole-pixel step of disparities [min_disparity,
// max_disparity] whose patch lies in the right image; the steps reaching min_zncc must form one
// run, the one through the match's own `disparity`. Another run is another place the match could
// as well be, and the match is refused. False at a left patch that leaves its image.
bool UniqueAlongRow(const GrayImage& left, const GrayImage& right, const Eigen::Vector2d& left_px, double disparity,
                    double min_disparity, double max_disparity, int radius, double min_zncc);

// The texture measure of a pixel that the image path requires before matching (min_gradient):
// the magnitude of the 3 x 3 Sobel gradient / 8, in gray levels per pixel, row-major. The one
// definition the matcher, the co-visibility count and the stereo grid share.
std::vector<float> GradientMagnitude(const GrayImage& image);

}  // namespace scenic
