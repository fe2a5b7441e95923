// Navigability of the map for a spherical robot: collision checks for positions and straight
// motions, and the set of empty voxels reachable from a start.
#pragma once

#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "geometry/voxel_map.h"

namespace scenic {

struct NavigabilityOptions {
  double robot_radius = 0.2;  // metres: radius of the sphere that must stay clear
  // Treat unobserved space as an obstacle. Unobserved space is seen from free space through its
  // frontier, so the frontier voxels become obstacles and unobserved voxels are never free.
  bool unobserved_is_obstacle = false;
  // The region the robot may be in (the experiment's --bounds): a position outside it is never
  // free, so no planner, tree or particle set leaves it. Default: anywhere in the map.
  std::optional<AlignedBox> region;

  void Check() const;  // throws std::invalid_argument naming the field
  bool InRegion(const Eigen::Vector3d& position) const {
    return !region || Contains(*region, position);
  }
};

// Collision model. A voxel counts as its circumscribed ball (radius h = resolution * sqrt(3) / 2)
// so that every test is conservative: position p is free iff
//   (1) p's voxel is not occupied (and, with unobserved_is_obstacle, not unobserved), and
//   (2) no obstacle voxel centre lies within clearance = robot_radius + h of p,
// where obstacle voxels are the occupied ones (plus the frontier, if unobserved_is_obstacle), and
//   (3) p lies in the region, when one is given.
// A straight motion is free iff positions sampled every resolution / 2 along it are free with
// the clearance inflated by half the step, which guarantees every point in between is free.
//
// Holds a reference to the map: it must outlive this object and not change while it is used.
// Thread safety: every method is const and safe to call concurrently.
class Navigability {
 public:
  Navigability(const VoxelMap& map, const NavigabilityOptions& options);

  const NavigabilityOptions& options() const { return options_; }
  double clearance() const { return clearance_; }

  bool IsPositionFree(const Eigen::Vector3d& position) const;
  bool IsMotionFree(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const;
  bool IsMotionFree(const Pose& from, const Pose& to) const {
    return IsMotionFree(from.position, to.position);
  }

  enum class ReachStatus { kOk, kStartOutsideMap, kStartBlocked };
  struct Reachable {
    ReachStatus status = ReachStatus::kOk;
    std::vector<std::uint64_t> voxels;  // packed keys, sorted: empty voxels with a free centre
    bool Contains(const VoxelKey& key) const;
  };
  // The dense grid ReachableFrom searches: the known bounds plus a one-voxel margin (so that
  // obstacles just outside them, frontier voxels, are inside), 1 where an empty voxel's centre is
  // free with the clearance (exact Euclidean distance transform). It depends on the map and the
  // options only, not on the start: agents starting elsewhere in the same map can share one.
  struct FreeGrid {
    bool valid = false;  // false: the map knows no voxel
    int lo[3] = {0, 0, 0}, dims[3] = {0, 0, 0};
    std::vector<std::uint8_t> navigable;  // index x + dims[0] * (y + dims[1] * z), from lo
    NavigabilityOptions options;          // what it was computed with
    double resolution = 0;
    bool Contains(const VoxelKey& k) const {
      for (int a = 0; a < 3; ++a)
        if (int(k[a]) < lo[a] || int(k[a]) >= lo[a] + dims[a]) return false;
      return true;
    }
    std::size_t IndexOf(const VoxelKey& k) const {  // k must be contained
      return std::size_t(int(k[0]) - lo[0]) +
             std::size_t(dims[0]) * (std::size_t(int(k[1]) - lo[1]) + std::size_t(dims[1]) * std::size_t(int(k[2]) - lo[2]));
    }
  };
  FreeGrid ComputeFreeGrid() const;
  // Empty voxels whose centres are free and that connect to the start voxel through chains of
  // face-adjacent such voxels (breadth-first search on the free grid). The start voxel itself
  // must be such a voxel, otherwise the status says why and the set is empty. The second form
  // searches a grid computed before by ComputeFreeGrid of a Navigability with the same options
  // on the same, unchanged map (std::invalid_argument if its options or resolution differ).
  Reachable ReachableFrom(const Eigen::Vector3d& start) const;
  Reachable ReachableFrom(const FreeGrid& grid, const Eigen::Vector3d& start) const;

 private:
  bool IsFreeWithClearance(const Eigen::Vector3d& position, double clearance) const;

  const VoxelMap& map_;
  NavigabilityOptions options_;
  double clearance_ = 0;
};

// A free grid computed once, on first use, by whichever thread asks first (Get is thread-safe):
// what several agents' reachability searches on one map version share. Holds a reference to the
// map, which must outlive it and not change while it is used.
class SharedFreeGrid {
 public:
  SharedFreeGrid(const VoxelMap& map, const NavigabilityOptions& options) : navigability_(map, options) {}
  const Navigability::FreeGrid& Get() const {
    std::call_once(once_, [this] { grid_ = navigability_.ComputeFreeGrid(); });
    return grid_;
  }

 private:
  Navigability navigability_;
  mutable std::once_flag once_;
  mutable Navigability::FreeGrid grid_;
};

// The space a robot's body occupies is free, as the robot knows: sets every voxel within the
// clearance (robot_radius + half a voxel diagonal, plus the quarter voxel by which IsMotionFree
// inflates it) of `position` that is not empty to empty
// (reconstruction outliers around a camera, or space no observation carved). Without it a planner
// refuses a start in collision and reachability finds nothing around an agent whose views gave no
// points. Returns the change report (empty if nothing changed); a position outside the map changes
// nothing.
IntegrationReport ClearRobotFootprint(VoxelMap* map, const Eigen::Vector3d& position, const NavigabilityOptions& options);

// Exact squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012) of a dense 3D
// grid, in place: on input 0 at obstacle cells and +inf elsewhere, on output the squared
// distance in cells to the nearest obstacle cell centre. Index = x + nx * (y + ny * z). The lines
// of each pass run in parallel (TBB); each is computed by one task, so the result is the same
// on any number of threads.
void SquaredDistanceTransform3d(std::vector<float>* grid, int nx, int ny, int nz);

// The cells of a dense grid (index x + dims[0] * (y + dims[1] * z)) connected to `start` through
// chains of face-adjacent cells with open[i] != 0: 1 in the returned grid, 0 elsewhere (all 0 if
// the start is closed). A scanline fill (runs along x, one seed per run in the rows beside them),
// the fast path of Navigability::ReachableFrom; std::invalid_argument if the sizes disagree or
// the start is outside the grid.
std::vector<std::uint8_t> ConnectedCells(const std::vector<std::uint8_t>& open, const int dims[3], std::size_t start);
// The same by breadth-first search, one cell at a time: the oracle of ConnectedCells.
std::vector<std::uint8_t> ConnectedCellsBreadthFirst(const std::vector<std::uint8_t>& open, const int dims[3],
                                                     std::size_t start);

}  // namespace scenic
