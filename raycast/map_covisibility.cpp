#include "raycast/map_covisibility.h"

#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <octomap/OcTree.h>

#include "geometry/option_check.h"

namespace scenic {
namespace {

octomap::point3d ToOcto(const Eigen::Vector3d& v) { return {float(v.x()), float(v.y()), float(v.z())}; }

// The centre of the first occupied voxel along the ray within `range`, unknown space transparent.
std::optional<Eigen::Vector3d> FirstOccupied(const octomap::OcTree& tree, const Eigen::Vector3d& origin,
                                             const Eigen::Vector3d& unit, double range) {
  octomap::point3d hit;
  if (!tree.castRay(ToOcto(origin), ToOcto(unit), hit, /*ignoreUnknownCells=*/true, range)) return std::nullopt;
  return Eigen::Vector3d(hit.x(), hit.y(), hit.z());
}

// The face of the axis-aligned voxel (centre, half edge) through which a ray enters it: the axis
// whose slab it enters last, and the side (-1: the face towards lower coordinates).
struct Face {
  int axis = 0, sign = 0;
};
Face EntryFace(const Eigen::Vector3d& centre, double half, const Eigen::Vector3d& origin, const Eigen::Vector3d& unit) {
  Face face;
  double last = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (unit(a) == 0) continue;
    const int sign = unit(a) > 0 ? -1 : 1;  // moving up an axis, the ray enters through its lower face
    const double t = (centre(a) + sign * half - origin(a)) / unit(a);
    if (t > last) {
      last = t;
      face = {a, sign};
    }
  }
  return face;
}

}  // namespace

void MapCovisibilityOptions::Check() const {
  const OptionCheckFailure fail("MapCovisibilityOptions");
  if (rays_x < 1 || rays_x > 1024) fail("rays_x", rays_x, "must be in [1, 1024]");
  if (rays_y < 1 || rays_y > 1024) fail("rays_y", rays_y, "must be in [1, 1024]");
}

double MapCovisibleShare(const VoxelMap& map, const Pose& left, const Pose& right, const PinholeCamera& camera,
                         const MapCovisibilityOptions& options) {
  options.Check();
  if (!left.IsFinite() || !right.IsFinite()) throw std::invalid_argument("MapCovisibleShare: a pose is not finite");
  if (map.NumOccupied() == 0) return 0.0;
  const octomap::OcTree& tree = map.octree();
  // "Next to it": the right camera's ray may enter a neighbour of the voxel first at a grazing angle.
  const double adjacent = std::sqrt(3.0) * map.resolution() + 1e-9;
  const double half = map.resolution() / 2;
  int shared = 0;
  for (int y = 0; y < options.rays_y; ++y)
    for (int x = 0; x < options.rays_x; ++x) {
      const double u = (x + 0.5) * camera.width / options.rays_x - 0.5, v = (y + 0.5) * camera.height / options.rays_y - 0.5;
      const Eigen::Vector3d ray = left.rotation * camera.PixelToRay(u, v);
      const Eigen::Vector3d unit = ray.normalized();
      // Depths in [near, far] along the ray are distances in [near, far] * |ray| (z = 1 per unit of ray).
      const Eigen::Vector3d start = left.position + camera.near * ray;
      const std::optional<Eigen::Vector3d> hit = FirstOccupied(tree, start, unit, (camera.far - camera.near) * ray.norm());
      if (!hit) continue;
      const Eigen::Vector3d in_right = right.WorldToCamera(*hit);
      if (!(in_right.z() >= camera.near && in_right.z() <= camera.far)) continue;
      const Eigen::Vector2d pixel = camera.Project(in_right);
      if (pixel.x() < -0.5 || pixel.y() < -0.5 || pixel.x() > camera.width - 0.5 || pixel.y() > camera.height - 0.5) continue;
      const Eigen::Vector3d to_hit = *hit - right.position;
      const std::optional<Eigen::Vector3d> seen = FirstOccupied(tree, right.position, to_hit.normalized(), to_hit.norm() + adjacent);
      if (!seen || (*seen - *hit).norm() > adjacent) continue;
      // The map's walls are one voxel thick: a camera on the other side reaches the same voxel
      // through its opposite face, and sees the other side of the wall.
      const Face a = EntryFace(*hit, half, start, unit), b = EntryFace(*seen, half, right.position, to_hit.normalized());
      if (!(a.axis == b.axis && a.sign != b.sign)) ++shared;
    }
  return double(shared) / double(options.rays_x * options.rays_y);
}

}  // namespace scenic
