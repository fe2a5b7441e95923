#include "recon/perspective_warp.h"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cmath>
#include <limits>
#include <vector>
#include <stdexcept>

#ifdef __AVX2__
#include <immintrin.h>
#endif

namespace scenic {
namespace {

constexpr int kFractionBits = 5, kFractions = 1 << kFractionBits;  // OpenCV's INTER_BITS, INTER_TAB_SIZE
constexpr int kBlockPixels = 32 * 32;                             // OpenCV's BLOCK_SZ^2
constexpr std::int64_t kUnit = 1024;  // the weights' denominator: a warped 8-bit value is k / 1024, k an integer

// The fixed-point source coordinates (1/32 pixel) of a block's row: pixel x1 of the block is
// (X0 + h00 x1, Y0 + h10 x1, W0 + h20 x1) homogeneous.
void BlockCoordinates(const double h[9], double x0, double y0, double w0, int count, int* xs, int* ys) {
  int x1 = 0;
#ifdef __AVX2__
  const __m256d h00 = _mm256_set1_pd(h[0]), h10 = _mm256_set1_pd(h[3]), h20 = _mm256_set1_pd(h[6]);
  const __m256d vx0 = _mm256_set1_pd(x0), vy0 = _mm256_set1_pd(y0), vw0 = _mm256_set1_pd(w0);
  const __m256d fractions = _mm256_set1_pd(kFractions), zero = _mm256_setzero_pd();
  const __m256d lowest = _mm256_set1_pd(double(INT_MIN)), highest = _mm256_set1_pd(double(INT_MAX));
  const __m256d four = _mm256_set1_pd(4);
  __m256d column = _mm256_set_pd(3, 2, 1, 0);
  for (; x1 + 4 <= count; x1 += 4, column = _mm256_add_pd(column, four)) {
    __m256d w = _mm256_add_pd(vw0, _mm256_mul_pd(h20, column));
    w = _mm256_and_pd(_mm256_cmp_pd(w, zero, _CMP_NEQ_UQ), _mm256_div_pd(fractions, w));
    __m256d fx = _mm256_mul_pd(_mm256_add_pd(vx0, _mm256_mul_pd(h00, column)), w);
    __m256d fy = _mm256_mul_pd(_mm256_add_pd(vy0, _mm256_mul_pd(h10, column)), w);
    // std::max(INT_MIN, std::min(INT_MAX, f)) as the scalar loop below (a NaN becomes INT_MAX).
    fx = _mm256_max_pd(_mm256_min_pd(fx, highest), lowest);
    fy = _mm256_max_pd(_mm256_min_pd(fy, highest), lowest);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(xs + x1), _mm256_cvtpd_epi32(fx));  // nearest even
    _mm_storeu_si128(reinterpret_cast<__m128i*>(ys + x1), _mm256_cvtpd_epi32(fy));
  }
#endif
  for (; x1 < count; ++x1) {
    double w = w0 + h[6] * x1;
    w = w != 0 ? kFractions / w : 0;
    xs[x1] = int(std::lrint(std::max(double(INT_MIN), std::min(double(INT_MAX), (x0 + h[0] * x1) * w))));
    ys[x1] = int(std::lrint(std::max(double(INT_MIN), std::min(double(INT_MAX), (y0 + h[3] * x1) * w))));
  }
}

struct Source {
  const std::uint8_t* pixels;
  int step, width, height;  // step in bytes
};

// The bilinear weights of a fixed-point coordinate's fractions, as OpenCV's float table holds them.
struct Weights {
  float w0, w1, w2, w3;
};
inline Weights FractionWeights(int x, int y) {
  const float ax = float(x & (kFractions - 1)) * (1.f / kFractions), ay = float(y & (kFractions - 1)) * (1.f / kFractions);
  return {(1.f - ay) * (1.f - ax), (1.f - ay) * ax, ay * (1.f - ax), ay * ax};
}

// One destination pixel from its fixed-point source coordinate, any position.
float Sample(const Source& s, int x, int y) {
  const int sx = std::clamp(x >> kFractionBits, SHRT_MIN, SHRT_MAX), sy = std::clamp(y >> kFractionBits, SHRT_MIN, SHRT_MAX);
  if (sx >= s.width || sx + 1 < 0 || sy >= s.height || sy + 1 < 0) return 0;  // all four outside
  const bool left = sx >= 0, right = sx + 1 < s.width, top = sy >= 0, bottom = sy + 1 < s.height;
  const std::uint8_t* row = s.pixels + std::ptrdiff_t(sy) * s.step;
  const float v0 = left && top ? float(row[sx]) : 0.f, v1 = right && top ? float(row[sx + 1]) : 0.f;
  const float v2 = left && bottom ? float(row[s.step + sx]) : 0.f, v3 = right && bottom ? float(row[s.step + sx + 1]) : 0.f;
  const Weights w = FractionWeights(x, y);
  return v0 * w.w0 + v1 * w.w1 + v2 * w.w2 + v3 * w.w3;
}

// A block's row of destination pixels; where eight in a row have all four neighbours inside the
// source, their offsets and weights are computed eight at a time (the reads stay scalar: gathers
// were slower on our machines).
void BlockRow(const Source& s, const int* xs, const int* ys, int count, float* out) {
  int x1 = 0;
#ifdef __AVX2__
  const __m256i mask = _mm256_set1_epi32(kFractions - 1), none = _mm256_setzero_si256(), minus_one = _mm256_set1_epi32(-1);
  const __m256i last_x = _mm256_set1_epi32(s.width - 1), last_y = _mm256_set1_epi32(s.height - 1);
  const __m256i short_min = _mm256_set1_epi32(SHRT_MIN), short_max = _mm256_set1_epi32(SHRT_MAX);
  const __m256i step = _mm256_set1_epi32(s.step);
  const __m256 scale = _mm256_set1_ps(1.f / kFractions), one = _mm256_set1_ps(1.f);
  for (; x1 + 8 <= count; x1 += 8) {
    const __m256i x = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(xs + x1));
    const __m256i y = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(ys + x1));
    const __m256i sx = _mm256_min_epi32(_mm256_max_epi32(_mm256_srai_epi32(x, kFractionBits), short_min), short_max);
    const __m256i sy = _mm256_min_epi32(_mm256_max_epi32(_mm256_srai_epi32(y, kFractionBits), short_min), short_max);
    // 0 <= sx < width - 1 and 0 <= sy < height - 1: remapBilinear's inlier test
    const __m256i inside_x = _mm256_andnot_si256(_mm256_cmpgt_epi32(none, sx), _mm256_cmpgt_epi32(last_x, sx));
    const __m256i inside_y = _mm256_andnot_si256(_mm256_cmpgt_epi32(none, sy), _mm256_cmpgt_epi32(last_y, sy));
    if (_mm256_movemask_epi8(_mm256_and_si256(inside_x, inside_y)) != -1) {
      // all four neighbours outside the source (Sample's first test): sx >= width, sx + 1 < 0, ...
      const __m256i outside = _mm256_or_si256(
          _mm256_or_si256(_mm256_cmpgt_epi32(sx, last_x), _mm256_cmpgt_epi32(minus_one, sx)),
          _mm256_or_si256(_mm256_cmpgt_epi32(sy, last_y), _mm256_cmpgt_epi32(minus_one, sy)));
      if (_mm256_movemask_epi8(outside) == -1) {
        _mm256_storeu_ps(out + x1, _mm256_setzero_ps());
        continue;
      }
      for (int k = 0; k < 8; ++k) out[x1 + k] = Sample(s, xs[x1 + k], ys[x1 + k]);
      continue;
    }
    const __m256 ax = _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(x, mask)), scale);
    const __m256 ay = _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(y, mask)), scale);
    const __m256 bx = _mm256_sub_ps(one, ax), by = _mm256_sub_ps(one, ay);
    alignas(32) int offset[8];
    alignas(32) float w0[8], w1[8], w2[8], w3[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(offset), _mm256_add_epi32(_mm256_mullo_epi32(sy, step), sx));
    _mm256_store_ps(w0, _mm256_mul_ps(by, bx));
    _mm256_store_ps(w1, _mm256_mul_ps(by, ax));
    _mm256_store_ps(w2, _mm256_mul_ps(ay, bx));
    _mm256_store_ps(w3, _mm256_mul_ps(ay, ax));
    for (int k = 0; k < 8; ++k) {
      const std::uint8_t* p = s.pixels + offset[k];
      out[x1 + k] = float(p[0]) * w0[k] + float(p[1]) * w1[k] + float(p[s.step]) * w2[k] + float(p[s.step + 1]) * w3[k];
    }
  }
#endif
  for (; x1 < count; ++x1) out[x1] = Sample(s, xs[x1], ys[x1]);
}

}  // namespace

PerspectiveWarp::PerspectiveWarp(const cv::Mat& src, const double h[9], cv::Size size)
    : size_(size) {
  if (src.empty() || src.type() != CV_8UC1) throw std::invalid_argument("PerspectiveWarp: the source must be a non-empty CV_8UC1 image");
  if (size.width < 1 || size.height < 1) throw std::invalid_argument("PerspectiveWarp: the destination must have at least one pixel");
  for (int k = 0; k < 9; ++k) {
    if (!std::isfinite(h[k])) throw std::invalid_argument("PerspectiveWarp: the homography is not finite");
    h_[k] = h[k];
  }
  pixels_ = src.ptr<std::uint8_t>(0);
  step_ = int(src.step[0]);
  width_ = src.cols;
  height_ = src.rows;
  // OpenCV's block: 16 rows (fewer in a shorter image) by as many columns as make 1024 pixels.
  block_columns_ = std::min(kBlockPixels / std::min(16, size.height), size.width);
}

void PerspectiveWarp::Row(int y, float* out) const {
  const Source s{pixels_, step_, width_, height_};
  const double* h = h_;
  int xs[kBlockPixels], ys[kBlockPixels];
  for (int x = 0; x < size_.width; x += block_columns_) {
    const int count = std::min(block_columns_, size_.width - x);
    BlockCoordinates(h, h[0] * x + h[1] * y + h[2], h[3] * x + h[4] * y + h[5], h[6] * x + h[7] * y + h[8], count, xs, ys);
    BlockRow(s, xs, ys, count, out + x);
  }
}

void WarpPerspectiveLinear(const cv::Mat& src, const double h[9], cv::Size size, cv::Mat* dst) {
  const PerspectiveWarp warp(src, h, size);
  dst->create(size, CV_32FC1);
  for (int y = 0; y < size.height; ++y) warp.Row(y, dst->ptr<float>(y));
}

void WarpedWindowSums(const cv::Mat& left, const PerspectiveWarp& warp, const WindowGrid& grid, WindowPairSums3* out) {
  const cv::Rect& rect = grid.rect;
  if (left.type() != CV_8UC1) throw std::invalid_argument("WarpedWindowSums: the left image must be CV_8UC1");
  if ((rect & cv::Rect(0, 0, left.cols, left.rows)) != rect || rect.size() != warp.size() || rect.area() > (1 << 26))
    throw std::invalid_argument("WarpedWindowSums: the rectangle must lie inside the left image, be the warp's size and hold at most 2^26 pixels");
  if (grid.stride < 1 || grid.radius < 0 || grid.columns < 0 || grid.rows < 0)
    throw std::invalid_argument("WarpedWindowSums: stride >= 1, radius >= 0, columns and rows >= 0");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::fill(out, out + std::size_t(grid.columns) * std::size_t(grid.rows), WindowPairSums3{nan, nan, nan});
  const int width = rect.width, r = grid.radius, side = 2 * r + 1;
  // The last `side` rows' values per column (in slot row % side), in units of 2^-10 (b, a b) and
  // 2^-20 (b^2): exact integers (see the header); their column sums over those rows; one grid row's
  // prefix sums along the row.
  const std::size_t w = std::size_t(width);
  std::vector<std::int32_t> k_rows(std::size_t(side) * w), p_rows(std::size_t(side) * w);
  std::vector<std::int64_t> kk_rows(std::size_t(side) * w);
  std::vector<std::int64_t> k_column(w, 0), kk_column(w, 0), p_column(w, 0);
  std::vector<std::int64_t> k_prefix(w + 1, 0), kk_prefix(w + 1, 0), p_prefix(w + 1, 0);
  std::vector<float> warped(w);
  int j = 0;  // the next grid row to sum
  while (j < grid.rows && grid.v0 + j * grid.stride - r - rect.y < 0) ++j;  // its window starts above the rectangle
  for (int y = 0; y < rect.height && j < grid.rows; ++y) {
    warp.Row(y, warped.data());
    const std::uint8_t* a = left.ptr<std::uint8_t>(rect.y + y) + rect.x;
    const std::size_t slot = std::size_t(y % side) * w;
    std::int32_t* k = k_rows.data() + slot;
    std::int32_t* p = p_rows.data() + slot;
    std::int64_t* kk = kk_rows.data() + slot;
    if (y >= side)  // the row leaving the windows
      for (std::size_t x = 0; x < w; ++x) {
        k_column[x] -= k[x];
        kk_column[x] -= kk[x];
        p_column[x] -= p[x];
      }
    for (std::size_t x = 0; x < w; ++x) {
      const float b = warped[x];
      k[x] = std::int32_t(b * float(kUnit));               // b = k / 1024 exactly
      p[x] = std::int32_t(float(a[x]) * b * float(kUnit));  // the float product, as cv::multiply's
      kk[x] = std::int64_t(k[x]) * k[x];
      k_column[x] += k[x];
      kk_column[x] += kk[x];
      p_column[x] += p[x];
    }
    if (y + 1 < side || grid.v0 + j * grid.stride + r - rect.y != y) continue;  // no window ends on this row
    for (std::size_t x = 0; x < w; ++x) {
      k_prefix[x + 1] = k_prefix[x] + k_column[x];
      kk_prefix[x + 1] = kk_prefix[x] + kk_column[x];
      p_prefix[x + 1] = p_prefix[x] + p_column[x];
    }
    for (; j < grid.rows && grid.v0 + j * grid.stride + r - rect.y == y; ++j)
      for (int i = 0; i < grid.columns; ++i) {
        const int x0 = grid.u0 + i * grid.stride - r - rect.x, x1 = x0 + side;  // prefix indices
        if (x0 < 0 || x1 > width) continue;
        WindowPairSums3& o = out[std::size_t(j) * std::size_t(grid.columns) + std::size_t(i)];
        o.b = double(k_prefix[std::size_t(x1)] - k_prefix[std::size_t(x0)]) / kUnit;
        o.bb = double(kk_prefix[std::size_t(x1)] - kk_prefix[std::size_t(x0)]) / (double(kUnit) * kUnit);
        o.ab = double(p_prefix[std::size_t(x1)] - p_prefix[std::size_t(x0)]) / kUnit;
      }
  }
}

double ZnccFromLeftVariance(double n, double flat_variance, double sa, double var_a, double sb, double sbb, double sab) {
  const double var_b = sbb - sb * sb / n;
  if (!(var_a > flat_variance * n && var_b > flat_variance * n)) return std::numeric_limits<double>::quiet_NaN();
  return (sab - sa * sb / n) / std::sqrt(var_a * var_b);
}

void ZnccRow(double n, double flat_variance, const double* sa, const double* var_a, const WindowPairSums3* sums, int count,
             float* out) {
  int i = 0;
#ifdef __AVX2__
  const __m256d vn = _mm256_set1_pd(n), flat = _mm256_set1_pd(flat_variance * n);
  const __m256d nan = _mm256_set1_pd(std::numeric_limits<double>::quiet_NaN());
  for (; i + 4 <= count; i += 4) {
    const WindowPairSums3* s = sums + i;
    const __m256d b = _mm256_set_pd(s[3].b, s[2].b, s[1].b, s[0].b);
    const __m256d bb = _mm256_set_pd(s[3].bb, s[2].bb, s[1].bb, s[0].bb);
    const __m256d ab = _mm256_set_pd(s[3].ab, s[2].ab, s[1].ab, s[0].ab);
    const __m256d a = _mm256_loadu_pd(sa + i), va = _mm256_loadu_pd(var_a + i);
    const __m256d vb = _mm256_sub_pd(bb, _mm256_div_pd(_mm256_mul_pd(b, b), vn));
    const __m256d flat_enough = _mm256_and_pd(_mm256_cmp_pd(va, flat, _CMP_GT_OQ), _mm256_cmp_pd(vb, flat, _CMP_GT_OQ));
    const __m256d z = _mm256_div_pd(_mm256_sub_pd(ab, _mm256_div_pd(_mm256_mul_pd(a, b), vn)), _mm256_sqrt_pd(_mm256_mul_pd(va, vb)));
    _mm_storeu_ps(out + i, _mm256_cvtpd_ps(_mm256_blendv_pd(nan, z, flat_enough)));
  }
#endif
  for (; i < count; ++i)
    out[i] = float(ZnccFromLeftVariance(n, flat_variance, sa[i], var_a[i], sums[i].b, sums[i].bb, sums[i].ab));
}

}  // namespace scenic
