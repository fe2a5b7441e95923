#include "raycast/renderer.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "geometry/option_check.h"

namespace scenic {
namespace {

inline std::uint64_t Mix(std::uint64_t x) {  // splitmix64 finaliser
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

inline double LatticeValue(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
  // One finaliser over a linear combination: enough decorrelation for texture, and cheap (the
  // texture is most of the render time).
  const std::uint64_t h = Mix(seed ^ (std::uint64_t(x) * 0x9e3779b97f4a7c15ull) ^
                              (std::uint64_t(y) * 0xc2b2ae3d27d4eb4full) ^ (std::uint64_t(z) * 0x165667b19e3779f9ull));
  return double(h >> 11) * (1.0 / 9007199254740992.0);  // [0, 1)
}

inline double Smooth(double t) { return t * t * (3.0 - 2.0 * t); }

// Trilinearly interpolated value noise in [0, 1).
double ValueNoise(const Eigen::Vector3d& p, std::uint64_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const auto ix = std::int64_t(fx), iy = std::int64_t(fy), iz = std::int64_t(fz);
  const double tx = Smooth(p.x() - fx), ty = Smooth(p.y() - fy), tz = Smooth(p.z() - fz);
  double c[2][2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) c[dz][dy][dx] = LatticeValue(ix + dx, iy + dy, iz + dz, seed);
  auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  const double y0 = lerp(lerp(c[0][0][0], c[0][0][1], tx), lerp(c[0][1][0], c[0][1][1], tx), ty);
  const double y1 = lerp(lerp(c[1][0][0], c[1][0][1], tx), lerp(c[1][1][0], c[1][1][1], tx), ty);
  return lerp(y0, y1, tz);
}

const Eigen::Matrix3d& OctaveRotation(int octave) {
  static const std::vector<Eigen::Matrix3d> rotations = [] {
    std::vector<Eigen::Matrix3d> r;
    for (int o = 0; o < 12; ++o) {
      const Eigen::Vector3d axis(std::cos(2.4 * o), std::sin(2.4 * o), 0.7);
      r.push_back(Eigen::AngleAxisd(0.6 + 1.3 * o, axis.normalized()).toRotationMatrix());
    }
    return r;
  }();
  return rotations[std::size_t(octave) % rotations.size()];
}

}  // namespace

void RenderOptions::Check() const {
  const OptionCheckFailure fail("RenderOptions");
  if (!std::isfinite(coarsest_wavelength) || coarsest_wavelength <= 0)
    fail("coarsest_wavelength", coarsest_wavelength, "must be finite and positive");
  if (octaves < 1 || octaves > 12) fail("octaves", octaves, "must be in [1, 12]");
  if (!(ambient >= 0 && ambient <= 1)) fail("ambient", ambient, "must be in [0, 1]");
  if (threads < 0) fail("threads", threads, "must be >= 0");
}

double TextureAlbedo(const Eigen::Vector3d& world, double footprint, const RenderOptions& options) {
  // Octaves of equal amplitude (the coarsest at 0.6, so that it does not drown local contrast),
  // so that every scale down to the pixel has texture; an octave
  // fades from full weight at 3 pixels per wavelength to zero at 1.5. The weighted sum is
  // normalised by the root of the summed squared weights, which keeps its spread the same
  // however many octaves are visible.
  double value = 0, weight_squares = 0;
  double wavelength = options.coarsest_wavelength;
  for (int o = 0; o < options.octaves; ++o) {
    const double pixels_per_wavelength = wavelength / std::max(footprint, 1e-9);
    const double w = o == 0 ? 0.6 : std::clamp((pixels_per_wavelength - 1.5) / 1.5, 0.0, 1.0);
    if (w <= 0) break;  // finer octaves are smaller still
    // Each octave's lattice is rotated differently so that no axis-aligned blockiness shows on
    // axis-aligned walls.
    const Eigen::Vector3d p = OctaveRotation(o) * world / wavelength;
    value += w * (ValueNoise(p, options.texture_seed + std::uint64_t(o) * 7919u) - 0.5);
    weight_squares += w * w;
    wavelength /= 2.7;
  }
  // One octave of value noise has a standard deviation of about 0.12. A soft sigmoid x/sqrt(1+x^2)
  // rather than a clamp keeps some gradient in the brightest and darkest patches (no flat,
  // saturated areas), and costs far less than tanh.
  const double x = 2.5 * value / std::sqrt(weight_squares);
  return 0.5 + 0.42 * x / std::sqrt(1.0 + x * x);
}

RenderedImage Render(const MeshScene& scene, const Pose& pose, const PinholeCamera& camera,
                     const RenderOptions& options) {
  camera.Check();
  options.Check();
  if (!pose.IsFinite()) throw std::invalid_argument("Render: pose is not finite");
  RenderedImage image;
  image.width = camera.width;
  image.height = camera.height;
  const std::size_t pixels = std::size_t(camera.width) * std::size_t(camera.height);
  image.gray.assign(pixels, 0);
  image.depth.assign(pixels, 0.0f);
  const Eigen::Matrix3d rotation = pose.rotation.toRotationMatrix();
  const Eigen::Vector3d key_light = Eigen::Vector3d(0.3, 0.2, 1.0).normalized();
  const double headlight = (1.0 - options.ambient) * 0.7, key = (1.0 - options.ambient) * 0.3;
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, camera.height, 4), [&](const tbb::blocked_range<int>& rows) {
      for (int v = rows.begin(); v != rows.end(); ++v) {
        for (int u = 0; u < camera.width; ++u) {
          const Eigen::Vector3d d_camera = camera.PixelToRay(u, v);  // z = 1: t is depth
          const Eigen::Vector3d d = rotation * d_camera;
          const auto hit = scene.Intersect(pose.position, d, camera.near, camera.far);
          if (!hit) continue;
          const std::size_t i = std::size_t(v) * std::size_t(camera.width) + std::size_t(u);
          image.depth[i] = float(hit->t);
          if (options.depth_only) continue;
          const Eigen::Vector3d world = pose.position + hit->t * d;
          const double range = hit->t * d.norm();
          const Eigen::Vector3d to_camera = -d.normalized();
          const double cos_view = std::abs(hit->normal.dot(to_camera));
          // Metres per pixel on the surface: range / f, stretched by obliquity.
          const double footprint = range / camera.fx / std::max(cos_view, 0.2);
          const double albedo = TextureAlbedo(world, footprint, options);
          const double shade = options.ambient + headlight * cos_view +
                               key * std::max(0.0, hit->normal.dot(key_light));
          image.gray[i] = std::uint8_t(std::clamp(std::lround(255.0 * albedo * shade), 0L, 255L));
        }
      }
    });
  });
  return image;
}

}  // namespace scenic
