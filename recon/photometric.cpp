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
