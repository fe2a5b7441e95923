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

// The texture measure of a pixel that the image path requires before matching (min_gradient):
// the magnitude of the 3 x 3 Sobel gradient / 8, in gray levels per pixel, row-major. The one
// definition the matcher, the co-visibility count and the stereo grid share.
std::vector<float> GradientMagnitude(const GrayImage& image);

}  // namespace scenic
