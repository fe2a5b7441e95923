#include "recon/photometric.h"

#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "recon/opencv_image.h"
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

// The steps of UniqueAlongRow, in order.
namespace unique_row {

// The candidates are scored in blocks of kBlock held in registers (GCC/Clang vector extensions,
// lowered to what -march allows); buffers are padded by a block so the last one may read past.
constexpr int kLanes = 16, kVectors = 4, kBlock = kLanes * kVectors;

// The left patch, zero-mean, into *patch (side x side, row-major); returns its variance.
double ZeroMeanPatch(const GrayImage& left, const Eigen::Vector2d& left_px, int radius, std::vector<float>* patch) {
  const int side = 2 * radius + 1;
  const double n = double(side * side);
  const Sampler sl(left, left_px, radius);
  patch->assign(std::size_t(side * side), 0.f);
  double mean = 0;
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) mean += ((*patch)[std::size_t((dv + radius) * side + du + radius)] = float(sl(du, dv)));
  mean /= n;
  double variance = 0;
  for (float& x : *patch) {
    x = float(x - mean);
    variance += double(x) * x;
  }
  return variance / n;
}

// The band of right rows the candidates cover (side rows of `columns` from (bx, by)), bilinear in
// both directions (one fraction each). Vertical interpolation first, then horizontal, each a loop
// the compiler vectorises (the band was most of the check's time when every sample clamped its
// indices); the pixel past the last column repeats it, as the bilinear sampler gives that pixel
// weight 0.
void InterpolateBand(const GrayImage& right, double bx, double by, int side, int columns, std::vector<float>* band) {
  thread_local std::vector<float> vertical;
  const int ix = int(std::floor(bx)), iy = int(std::floor(by));
  const float fx = float(bx - ix), fy = float(by - iy);
  band->assign(std::size_t(side) * std::size_t(columns) + kBlock, 0.f);  // the last block reads past the last row
  vertical.assign(std::size_t(columns) + 1, 0.f);
  const int available = std::min(columns + 1, right.width - ix);
  for (int r = 0; r < side; ++r) {
    int y = iy + r;
    float wy = fy;
    if (y > right.height - 2) y = right.height - 2, wy = 1.f;
    const std::uint8_t* row = right.pixels.data() + std::size_t(y) * std::size_t(right.width) + std::size_t(ix);
    const std::uint8_t* next = row + right.width;
    for (int j = 0; j < available; ++j) vertical[std::size_t(j)] = (1 - wy) * float(row[j]) + wy * float(next[j]);
    for (int j = available; j <= columns; ++j) vertical[std::size_t(j)] = vertical[std::size_t(available - 1)];
    float* out = band->data() + std::size_t(r) * std::size_t(columns);
    for (int j = 0; j < columns; ++j) out[j] = (1 - fx) * vertical[std::size_t(j)] + fx * vertical[std::size_t(j) + 1];
  }
}

// Cross-correlation of each candidate's right patch with the zero-mean left patch (no right mean
// needed), in blocks of candidates held in registers across the whole patch (a pass per patch
// pixel over all candidates stored and reloaded them: half the check's time); four independent
// accumulators, as one or two left the loop waiting on the multiply-add's latency.
void CrossCorrelate(const std::vector<float>& band, const std::vector<float>& patch, int side, int columns, int count,
                    std::vector<float>* cross) {
  cross->assign(std::size_t(count) + kBlock, 0.f);
  using Floats = float __attribute__((vector_size(kLanes * sizeof(float))));
  for (int k0 = 0; k0 < count; k0 += kBlock) {
    Floats acc[kVectors] = {};
    for (int r = 0; r < side; ++r) {
      const float* b = band.data() + std::size_t(r) * std::size_t(columns) + std::size_t(k0);
      const float* w = patch.data() + std::size_t(r * side);
      for (int c = 0; c < side; ++c)
        for (int i = 0; i < kVectors; ++i) {
          Floats x;
          std::memcpy(&x, b + c + i * kLanes, sizeof x);
          acc[i] += w[c] * x;
        }
    }
    std::memcpy(cross->data() + k0, acc, sizeof acc);
  }
}

// Whether each candidate's ZNCC reaches min_zncc, the right patches' sums from column sums; without
// a square root or a division per candidate when min_zncc > 0 (both sides positive, squared).
void MarkCorrelating(const std::vector<float>& band, const std::vector<float>& cross, int side, int columns, int count,
                     double variance, double min_zncc, std::vector<char>* above) {
  thread_local std::vector<float> column_sum, column_squares;
  const double n = double(side * side);
  column_sum.assign(std::size_t(columns), 0.f);
  column_squares.assign(std::size_t(columns), 0.f);
  for (int r = 0; r < side; ++r) {
    const float* b = band.data() + std::size_t(r) * std::size_t(columns);
    for (int j = 0; j < columns; ++j) {
      column_sum[std::size_t(j)] += b[j];
      column_squares[std::size_t(j)] += b[j] * b[j];
    }
  }
  above->assign(static_cast<std::size_t>(count), 0);
  double sum = 0, squares = 0;
  for (int j = 0; j < side - 1; ++j) sum += column_sum[std::size_t(j)], squares += column_squares[std::size_t(j)];
  // With s2 = n^2 var_right = n squares - sum^2: ZNCC = cross / sqrt(var_left s2).
  const double bound = min_zncc * min_zncc * variance, flat = 1e-6 * n * n;
  for (int k = 0; k < count; ++k) {
    sum += column_sum[std::size_t(k + side - 1)];
    squares += column_squares[std::size_t(k + side - 1)];
    const double s2 = n * squares - sum * sum, c = cross[std::size_t(k)];
    (*above)[std::size_t(k)] = s2 > flat && (min_zncc > 0 ? c > 0 && c * c >= bound * s2
                                                          : c / std::sqrt(variance * s2) >= min_zncc);
    sum -= column_sum[std::size_t(k)];
    squares -= column_squares[std::size_t(k)];
  }
}

}  // namespace unique_row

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
  // Buffers kept per thread: the check runs ~40 k times per pair.
  thread_local std::vector<float> patch, band, cross;
  thread_local std::vector<char> above;
  const double variance = unique_row::ZeroMeanPatch(left, left_px, radius, &patch);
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
  unique_row::InterpolateBand(right, x0 - radius, left_px.y() - radius, side, columns, &band);
  unique_row::CrossCorrelate(band, patch, side, columns, count, &cross);
  unique_row::MarkCorrelating(band, cross, side, columns, count, variance, min_zncc, &above);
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
  const cv::Mat gray = opencv::AsMat(image);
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
