// The NBV cost of section 3.2.2 (eqs. 2-4) for batches of candidate poses, on Embree + TBB, and
// its reference evaluator on OctoMap's castRay.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "geometry/voxel_map.h"
#include "raycast/map_scene.h"
#include "raycast/view_cost.h"

namespace scenic {

// ---- The equations, one function each ------------------------------------------------------

// Eq. 2: phi(r, p) = exp(-|| lambda_p e_p x r ||), with r the unit ray direction and lambda_e the
// point's largest covariance eigenvalue (in the reference unit) times its unit eigenvector. It is
// lowest when r is perpendicular to e_p: that view reduces the point's uncertainty most.
double PointRayCost(const Eigen::Vector3d& lambda_e, const Eigen::Vector3d& unit_ray);

// Eq. 3: psi(r, v) = mean over the points p of voxel v of phi(r, p). A voxel without points
// (possible only in hand-built maps) has psi = 1: nothing is known to be uncertain there.
double VoxelRayCost(std::span<const Eigen::Vector3d> lambda_es, const Eigen::Vector3d& unit_ray);

// Eq. 4: C_view = mean over the rays of their costs (psi for a ray that hits an occupied voxel,
// gamma otherwise). An empty ray set is a contract violation (std::invalid_argument).
double ViewCost(std::span<const double> ray_costs);

// ---- Options and the ray grid --------------------------------------------------------------

struct NbvCostOptions {
  int rays_x = 32;      // rays across the image (subsampled pixel grid)
  int rays_y = 24;      // rays down the image
  double gamma = 0.7;   // cost of a ray that sees unobserved space or nothing (exploration 0 .. refinement 1)
  int threads = 0;      // worker threads for batches; 0 = all available
  int grain = 8;        // poses per TBB task (chosen by bench_raycast: see docs/performance.md)
  // Depth (m) before which a ray looks through unobserved space: its cost voxel is the first
  // occupied voxel, or the first unobserved voxel bordering free space (a frontier voxel) that it
  // enters at depth >= look_through. At or below the camera's near depth (the default 0) it is
  // the paper's rule, the first voxel that is not empty. Section 3.2.2 prices what a view will
  // observe; a sliver of unobserved space next to the camera (the free space a pair carves is a
  // fan along its points' rays, and beside an agent's path only its body is cleared) hides
  // nothing the camera would not see through, so pricing the whole ray gamma there predicts a
  // gain the view does not bring (docs/exploration.md, "Looking through unobserved space").
  double look_through = 0;
  void Check() const;   // throws std::invalid_argument naming the field
};

// Ray directions in camera coordinates through a rays_x x rays_y grid of the image, at the
// centres of equal cells: u = (i + 0.5) width / rays_x - 0.5. Each direction has z = 1, so a ray
// parameter t is the depth: Embree's [tnear, tfar] = [camera.near, camera.far] clips the rays to
// the camera's depth range.
std::vector<Eigen::Vector3d> CameraRayGrid(const PinholeCamera& camera, int rays_x, int rays_y);

// What one ray of a view saw (for oracle tests and diagnostics).
struct RayResult {
  HitKind kind = HitKind::kNone;  // occupied, frontier or nothing within range
  std::uint64_t key = 0;          // packed voxel key of the hit (0 if none)
  double cost = 0;                // psi or gamma
};

// ---- Fast path: Embree + TBB --------------------------------------------------------------

// Thread safety: Evaluate may be called from one thread at a time per evaluator (it runs its
// own parallel loop); the scene must not be rebuilt meanwhile.
class NbvCostEvaluator : public ViewCostEvaluator {
 public:
  NbvCostEvaluator(const MapScene& scene, const PinholeCamera& camera, const NbvCostOptions& options = {});

  // C_view of every pose, in parallel over poses. Deterministic: the same inputs give
  // bit-identical costs for any thread count (each pose is summed by one task, in ray order).
  // A non-finite pose throws std::invalid_argument naming its index, before any work.
  std::vector<double> Evaluate(std::span<const Pose> poses) const override;
  // Same, first hits only (no psi): the traversal cost alone, for benchmarks. Returns the
  // number of rays that hit a box.
  std::uint64_t CountHits(std::span<const Pose> poses) const;
  // Per-ray results of one pose.
  std::vector<RayResult> CastView(const Pose& pose) const;

  std::size_t rays_per_view() const override { return grid_.size(); }
  const PinholeCamera& camera() const override { return camera_; }
  const NbvCostOptions& options() const { return options_; }

 private:
  double EvaluateOne(const Pose& pose) const;
  double EvaluateOneLookingThrough(const Pose& pose) const;
  // Ray i of the grid from a camera at (rotation, origin): what it meets first, and its cost.
  RayResult CastRay(MapIntersectContext* context, const Eigen::Matrix3f& rotation, const Eigen::Vector3f& origin,
                    std::size_t i) const;
  bool LooksThrough() const { return options_.look_through > camera_.near; }

  const MapScene& scene_;
  PinholeCamera camera_;
  NbvCostOptions options_;
  std::vector<Eigen::Vector3d> grid_;  // camera-frame directions, z = 1
  std::vector<float> grid_inverse_norm_;
};

// ---- Reference: OctoMap castRay -----------------------------------------------------------

// The same cost computed the obvious way: for each ray, OctoMap's castRay from the point at
// depth `near` along the ray, stopping at the first occupied or unobserved voxel
// (ignoreUnknownCells = false) or at the remaining range; psi in double precision with std::exp.
// With options.look_through beyond `near`: OctoMap's computeRayKeys over the ray's depth range,
// each voxel's entry depth by the slab test in double, and the first voxel that is occupied or
// a frontier voxel entered at depth >= look_through.
// It is the oracle of the tests and the baseline of the benchmark. Thread safe (const).
class ReferenceNbvCost {
 public:
  ReferenceNbvCost(const VoxelMap& map, const PinholeCamera& camera, const NbvCostOptions& options = {},
                   const MapSceneOptions& scene_options = {});
  double Evaluate(const Pose& pose) const;
  // Batch with TBB over poses (for the benchmark's thread comparison).
  std::vector<double> Evaluate(std::span<const Pose> poses) const;
  std::vector<RayResult> CastView(const Pose& pose) const;

 private:
  // `lambda_es`: a scratch buffer the rays of one view share.
  RayResult WalkLookingThrough(const Pose& pose, const Eigen::Vector3d& direction, std::vector<Eigen::Vector3d>* lambda_es) const;
  RayResult OccupiedHit(const VoxelKey& key, const Eigen::Vector3d& unit_ray, std::vector<Eigen::Vector3d>* lambda_es) const;  // psi, eq. 3
  const VoxelMap& map_;
  PinholeCamera camera_;
  NbvCostOptions options_;
  double lambda_unit_;
  std::vector<Eigen::Vector3d> grid_;
};

}  // namespace scenic
