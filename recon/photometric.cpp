#include "recon/photometric.h"

#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "recon/pair_reconstruction.h"

namespace scenic {
namespace {

// Bilinear samples of an image at a fixed fractional offset from integer pixels.
class Sampler {
 public:
  Sampler(const GrayImage& image, const Eigen::Vector2d& centre, int radius) : image_(image) {
    u0_ = int(std::floor(centre.x()));
    v0_ = int(std::floor(centre.y()));
    fu_ = centre.x() - u0_;
    fv_ = centre.y() - v0_;
    // At the last column or row the weight of the pixel beyond is 0: step back one pixel instead.
    if (u0_ + radius >= image.width - 1) {
      --u0_;
      fu_ += 1;
    }
    if (v0_ + radius >= image.height - 1) {
      --v0_;
      fv_ += 1;
    }
  }
  double operator()(int du, int dv) const {
    const std::uint8_t* row = image_.pixels.data() + std::size_t(v0_ + dv) * std::size_t(image_.width) + std::size_t(u0_ + du);
    const std::uint8_t* next = row + image_.width;
    return (1 - fv_) * ((1 - fu_) * row[0] + fu_ * row[1]) + fv_ * ((1 - fu_) * next[0] + fu_ * next[1]);
  }

 private:
  const GrayImage& image_;
  int u0_ = 0, v0_ = 0;
  double fu_ = 0, fv_ = 0;
};

bool PatchInside(const GrayImage& image, const Eigen::Vector2d& p, int radius) {
  return p.x() - radius >= 0 && p.y() - radius >= 0 && p.x() + radius <= image.width - 1 &&
         p.y() + radius <= image.height - 1;
}

}  // namespace

double PatchZncc(const GrayImage& a, const Eigen::Vector2d& pa, const GrayImage& b, const Eigen::Vector2d& pb, int radius) {
  if (!PatchInside(a, pa, radius) || !PatchInside(b, pb, radius) || a.width < 2 || b.width < 2) return NAN;
  // Every sample of a patch has the same fractional position: the bilinear weights are computed
  // once per patch (a sample on the last row or column gets weight 0 for the pixel beyond it).
  const Sampler sa(a, pa, radius), sb(b, pb, radius);
  double sum_a = 0, sum_b = 0, saa = 0, sbb = 0, sab = 0;
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) {
      const double x = sa(du, dv), y = sb(du, dv);
      sum_a += x;
      sum_b += y;
      saa += x * x;
      sbb += y * y;
      sab += x * y;
    }
  const double n = double((2 * radius + 1) * (2 * radius + 1));
  const double va = saa / n - (sum_a / n) * (sum_a / n), vb = sbb / n - (sum_b / n) * (sum_b / n);
  if (!(va > 1e-6 && vb > 1e-6)) return NAN;
  return (sab / n - (sum_a / n) * (sum_b / n)) / std::sqrt(va * vb);
}

bool UniqueAlongRow(const GrayImage& left, const GrayImage& right, const Eigen::Vector2d& left_px, double disparity,
                    double min_disparity, double max_disparity, int radius, double min_zncc) {
  if (!PatchInside(left, left_px, radius) || left.width < 2 || right.width < 2 || right.height != left.height) return false;
  const int side = 2 * radius + 1;
  const double n = double(side * side);
  // The left patch, zero-mean.
  const Sampler sl(left, left_px, radius);
  std::vector<float> patch(std::size_t(side * side));
  double mean = 0;
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) mean += (patch[std::size_t((dv + radius) * side + du + radius)] = float(sl(du, dv)));
  mean /= n;
  double variance = 0;
  for (float& x : patch) {
    x = float(x - mean);
    variance += double(x) * x;
  }
  variance /= n;
  if (!(variance > 1e-6)) return false;
  // Candidate k has its right patch centred at x0 + k (x0 = left x - max_disparity), clipped to the
  // patches inside the right image; all share x0's fractional part.
  double x0 = left_px.x() - max_disparity;
  int first = int(std::ceil(radius - x0)), last = int(std::floor(right.width - 1 - radius - x0));
  first = std::max(first, 0);
  last = std::min(last, int(std::floor(max_disparity - min_disparity)));
  const int match = int(std::lround(max_disparity - disparity));
  if (first > last) return true;  // nothing to compare with
  x0 += first;
  const int count = last - first + 1, columns = count + 2 * radius;
  // The band of right rows the candidates cover, bilinear in both directions (one fraction each).
  const double bx = x0 - radius, by = left_px.y() - radius;
  const int ix = int(std::floor(bx)), iy = int(std::floor(by));
  const float fx = float(bx - ix), fy = float(by - iy);
  std::vector<float> band(std::size_t(side) * std::size_t(columns));
  for (int r = 0; r < side; ++r) {
    const int y = std::min(iy + r, right.height - 2);
    const float wy = iy + r > right.height - 2 ? 1.f : fy;
    const std::uint8_t* row = right.pixels.data() + std::size_t(y) * std::size_t(right.width);
    const std::uint8_t* next = row + right.width;
    for (int j = 0; j < columns; ++j) {
      const int x = std::min(ix + j, right.width - 2);
      const float wx = ix + j > right.width - 2 ? 1.f : fx;
      const float top = (1 - wx) * row[x] + wx * row[x + 1], bottom = (1 - wx) * next[x] + wx * next[x + 1];
      band[std::size_t(r * columns + j)] = (1 - wy) * top + wy * bottom;
    }
  }
  // Cross-correlation with the zero-mean left patch (no right mean needed), and the right patches'
  // sums from column sums.
  std::vector<float> cross(std::size_t(count), 0.f), column_sum(std::size_t(columns), 0.f), column_squares(std::size_t(columns), 0.f);
  for (int r = 0; r < side; ++r) {
    const float* b = band.data() + std::size_t(r * columns);
    for (int j = 0; j < columns; ++j) {
      column_sum[std::size_t(j)] += b[j];
      column_squares[std::size_t(j)] += b[j] * b[j];
    }
    for (int c = 0; c < side; ++c) {
      const float w = patch[std::size_t(r * side + c)];
      const float* bc = b + c;
      for (int k = 0; k < count; ++k) cross[std::size_t(k)] += w * bc[k];
    }
  }
  std::vector<char> above(static_cast<std::size_t>(count));
  double sum = 0, squares = 0;
  for (int j = 0; j < side - 1; ++j) sum += column_sum[std::size_t(j)], squares += column_squares[std::size_t(j)];
  const double sigma_left = std::sqrt(variance);
  for (int k = 0; k < count; ++k) {
    sum += column_sum[std::size_t(k + side - 1)];
    squares += column_squares[std::size_t(k + side - 1)];
    const double vr = squares / n - (sum / n) * (sum / n);
    above[std::size_t(k)] = vr > 1e-6 && cross[std::size_t(k)] / n / (sigma_left * std::sqrt(vr)) >= min_zncc;
    sum -= column_sum[std::size_t(k)];
    squares -= column_squares[std::size_t(k)];
  }
  // The run through the match (the match itself passed at its sub-pixel position, even where its
  // whole-pixel neighbour's patch leaves the image), then any other.
  const auto passes = [&](int k) { return k >= 0 && k < count && above[std::size_t(k)]; };
  int lo = match - first, hi = match - first;
  while (passes(lo - 1)) --lo;
  while (passes(hi + 1)) ++hi;
  for (int k = 0; k < count; ++k)
    if (above[std::size_t(k)] && (k < lo || k > hi)) return false;
  return true;
}

std::vector<float> GradientMagnitude(const GrayImage& image) {
  const cv::Mat gray(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat gx, gy;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  std::vector<float> magnitude(std::size_t(image.width) * std::size_t(image.height));
  for (int v = 0; v < image.height; ++v)
    for (int u = 0; u < image.width; ++u)
      magnitude[std::size_t(v) * std::size_t(image.width) + std::size_t(u)] = std::hypot(gx.at<float>(v, u), gy.at<float>(v, u));
  return magnitude;
}

}  // namespace scenic
