// The photometric score of one window under a homography (plane_sweep.h's WarpedWindowZncc and
// its fast path FastWarpedWindowZncc).
#include "recon/plane_sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "recon/pair_reconstruction.h"
#include "recon/perspective_warp.h"
#include "recon/plane_sweep_internal.h"
#include "recon/rectified_stereo.h"
#include "recon/sweep_directions.h"

namespace scenic {

using namespace plane_sweep_detail;

namespace {

// ZNCC from window sums (n samples): NaN when either window is flat.
double ZnccFromSums(double n, double sa, double saa, double sb, double sbb, double sab) {
  return ZnccFromLeftVariance(n, kFlatVariance, sa, saa - sa * sa / n, sb, sbb, sab);
}

// The sums of a window pair sample by sample (a left value a, its right value b), for ZnccFromSums.
struct WindowPairSums {
  double sa = 0, saa = 0, sb = 0, sbb = 0, sab = 0;
  void Add(double a, double b) {
    sa += a;
    saa += a * a;
    sb += b;
    sbb += b * b;
    sab += a * b;
  }
  double Zncc(int radius) const { return ZnccFromSums((2 * radius + 1) * (2 * radius + 1), sa, saa, sb, sbb, sab); }
};

// FastWarpedWindowZncc's test of the window's four corners (see plane_sweep.h).
bool WarpedCornersInside(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                         int radius) {
  const int u0 = p.x() - radius, v0 = p.y() - radius, u1 = p.x() + radius, v1 = p.y() + radius;
  if (u0 < 0 || v0 < 0 || u1 >= left.width || v1 >= left.height) return false;
  for (const int u : {u0, u1})
    for (const int v : {v0, v1}) {
      const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
      if (!(x.z() > 0)) return false;
      const double qx = x.x() / x.z(), qy = x.y() / x.z();
      if (!(qx >= 0 && qy >= 0 && qx <= right.width - 1 && qy <= right.height - 1)) return false;
    }
  return true;
}

// The right image bilinearly at the homogeneous point x (inside it: WarpedCornersInside said so).
inline double RightSample(const GrayImage& right, const Eigen::Vector3d& x) {
  const double w = 1 / x.z(), qx = x.x() * w, qy = x.y() * w;
  // Rounding may put a sample a hair outside the image: the indices stay clamped as the oracle's.
  const int width = right.width;
  const int ix = std::clamp(int(qx), 0, width - 2), iy = std::clamp(int(qy), 0, right.height - 2);
  const double fx = qx - ix, fy = qy - iy;
  const std::uint8_t* top = right.pixels.data() + std::size_t(iy) * std::size_t(width) + std::size_t(ix);
  const std::uint8_t* bottom = top + width;
  return (1 - fy) * ((1 - fx) * top[0] + fx * top[1]) + fy * ((1 - fx) * bottom[0] + fx * bottom[1]);
}

// A window row's samples of the right image: the homogeneous points x0 + k step (k < count <= 16,
// accumulated one add at a time, as the one-sample loop did) sampled as RightSample does, four at a
// time in GCC's vector types: the same expression per lane, so the same rounding and the same fused
// multiply-adds as the scalar code (the oracle test compares them bit for bit); the reads scalar.
using Double4 = double __attribute__((vector_size(32)));
using Int4 = std::int32_t __attribute__((vector_size(16)));
// out holds 16 values (those past count are written and meaningless).
void RightSamplesRow(const GrayImage& right, Eigen::Vector3d x, const Eigen::Vector3d& step, int count, double* out) {
  alignas(32) double xs[16], ys[16], zs[16];
  for (int k = 0; k < count; ++k, x += step) {
    xs[k] = x.x();
    ys[k] = x.y();
    zs[k] = x.z();
  }
  for (int k = count; k < 16; ++k) {  // past count: the last sample again (computed, ignored)
    xs[k] = xs[count - 1];
    ys[k] = ys[count - 1];
    zs[k] = zs[count - 1];
  }
  const int width = right.width;
  const Int4 zero = {0, 0, 0, 0}, last_x = {width - 2, width - 2, width - 2, width - 2};
  const Int4 last_y = {right.height - 2, right.height - 2, right.height - 2, right.height - 2};
  for (int k = 0; k < count; k += 4) {
    Double4 px, py, pz;
    std::memcpy(&px, xs + k, sizeof(px));
    std::memcpy(&py, ys + k, sizeof(py));
    std::memcpy(&pz, zs + k, sizeof(pz));
    const Double4 w = 1 / pz, qx = px * w, qy = py * w;
    Int4 ix = __builtin_convertvector(qx, Int4), iy = __builtin_convertvector(qy, Int4);  // truncation, as int(q)
    ix = ix < zero ? zero : ix > last_x ? last_x : ix;
    iy = iy < zero ? zero : iy > last_y ? last_y : iy;
    const Double4 fx = qx - __builtin_convertvector(ix, Double4), fy = qy - __builtin_convertvector(iy, Double4);
    Int4 t0, t1, b0, b1;
    for (int lane = 0; lane < 4; ++lane) {
      const std::uint8_t* top = right.pixels.data() + std::size_t(iy[lane]) * std::size_t(width) + std::size_t(ix[lane]);
      t0[lane] = top[0];
      t1[lane] = top[1];
      b0[lane] = top[width];
      b1[lane] = top[width + 1];
    }
    const Double4 top0 = __builtin_convertvector(t0, Double4), top1 = __builtin_convertvector(t1, Double4);
    const Double4 bottom0 = __builtin_convertvector(b0, Double4), bottom1 = __builtin_convertvector(b1, Double4);
    const Double4 b = (1 - fy) * ((1 - fx) * top0 + fx * top1) + fy * ((1 - fx) * bottom0 + fx * bottom1);
    std::memcpy(out + k, &b, sizeof(b));
  }
}

}  // namespace

double FastWarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                            int radius) {
  if (!WarpedCornersInside(left, p, right, h, radius)) return NAN;
  const int u0 = p.x() - radius, side = 2 * radius + 1;
  const Eigen::Vector3d step = h.col(0);
  WindowPairSums sums;
  double samples[16];
  for (int v = p.y() - radius; v <= p.y() + radius; ++v) {
    const std::uint8_t* row = left.pixels.data() + std::size_t(v) * std::size_t(left.width) + std::size_t(u0);
    Eigen::Vector3d x = h * Eigen::Vector3d(u0, v, 1.0);
    if (side <= 16) {  // the sweep's windows (radius 7)
      RightSamplesRow(right, x, step, side, samples);
      for (int k = 0; k < side; ++k) sums.Add(row[k], samples[k]);
      continue;
    }
    for (int k = 0; k < side; ++k, x += step) sums.Add(row[k], RightSample(right, x));
  }
  return sums.Zncc(radius);
}

double WarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                        int radius) {
  WindowPairSums sums;
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) {
      const int u = p.x() + du, v = p.y() + dv;
      if (u < 0 || v < 0 || u >= left.width || v >= left.height) return NAN;
      const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
      if (!(x.z() > 0)) return NAN;
      const double qx = x.x() / x.z(), qy = x.y() / x.z();
      if (!(qx >= 0 && qy >= 0 && qx <= right.width - 1 && qy <= right.height - 1)) return NAN;
      const int x0 = std::min(int(qx), right.width - 2), y0 = std::min(int(qy), right.height - 2);
      const double fx = qx - x0, fy = qy - y0;
      sums.Add(left.At(u, v), (1 - fy) * ((1 - fx) * right.At(x0, y0) + fx * right.At(x0 + 1, y0)) +
                                  fy * ((1 - fx) * right.At(x0, y0 + 1) + fx * right.At(x0 + 1, y0 + 1)));
    }
  return sums.Zncc(radius);
}

}  // namespace scenic
