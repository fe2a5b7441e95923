#include "recon/photometric.h"

#include <cmath>

#include "recon/pair_reconstruction.h"

namespace scenic {
namespace {

double Bilinear(const GrayImage& image, double u, double v) {
  const int u0 = std::min(int(u), image.width - 2), v0 = std::min(int(v), image.height - 2);
  const double fu = u - u0, fv = v - v0;
  return (1 - fv) * ((1 - fu) * image.At(u0, v0) + fu * image.At(u0 + 1, v0)) +
         fv * ((1 - fu) * image.At(u0, v0 + 1) + fu * image.At(u0 + 1, v0 + 1));
}

bool PatchInside(const GrayImage& image, const Eigen::Vector2d& p, int radius) {
  return p.x() - radius >= 0 && p.y() - radius >= 0 && p.x() + radius <= image.width - 1 &&
         p.y() + radius <= image.height - 1;
}

}  // namespace

double PatchZncc(const GrayImage& a, const Eigen::Vector2d& pa, const GrayImage& b, const Eigen::Vector2d& pb, int radius) {
  if (!PatchInside(a, pa, radius) || !PatchInside(b, pb, radius) || a.width < 2 || b.width < 2) return NAN;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) {
      const double x = Bilinear(a, pa.x() + du, pa.y() + dv), y = Bilinear(b, pb.x() + du, pb.y() + dv);
      sa += x;
      sb += y;
      saa += x * x;
      sbb += y * y;
      sab += x * y;
    }
  const double n = double((2 * radius + 1) * (2 * radius + 1));
  const double va = saa / n - (sa / n) * (sa / n), vb = sbb / n - (sb / n) * (sb / n);
  if (!(va > 1e-6 && vb > 1e-6)) return NAN;
  return (sab / n - (sa / n) * (sb / n)) / std::sqrt(va * vb);
}

}  // namespace scenic
