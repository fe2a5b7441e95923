// The classic volumetric information gains as view costs beside eqs. 2-4, after Delmerico et al.,
// "A comparison of volumetric information gain metrics for active 3D object reconstruction",
// Autonomous Robots 2018 (rpg_ig_active_reconstruction). Each ray of the view's grid walks the
// map through empty and unobserved voxels (raycast/ray_march.h) up to the first occupied voxel or
// the range; the view's gain is the mean over rays of a per-ray gain in [0, 1], and its cost, for
// the SMC (w = 1 - C, eq. 1), is 1 - that mean:
//   unobserved  the unobserved voxels the ray crosses, per voxel a ray of that range crosses
//               (range / resolution): Delmerico's "unobserved voxel" gain, normalised;
//   entropy     the mean occupancy entropy (bits) of the voxels the ray crosses, unobserved ones at
//               p = 0.5 (1 bit): the "average entropy" gain;
//   rear-side   1 when the ray ends on an occupied voxel whose next voxel along the ray is
//               unobserved (the rear side of a surface seen from the front), else 0.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/types.h"
#include "geometry/voxel_map.h"
#include "raycast/ray_march.h"
#include "raycast/view_cost.h"

namespace scenic {

// The view costs the SMC goal may use: the paper's (eqs. 2-4) or one of the gains above.
enum class ViewGain { kPaper, kUnobserved, kEntropy, kRearSide };
const char* ToString(ViewGain gain);
std::optional<ViewGain> ParseViewGain(std::string_view name);  // "paper", "unobserved", "entropy", "rear-side"
std::string ViewGainNames();

// Per-ray gains (each a hand-computable function of what the ray crossed).
double OccupancyEntropy(double p);  // -p log2 p - (1 - p) log2(1 - p), 0 at p = 0 or 1
double UnobservedRayGain(std::uint32_t unobserved_voxels, double range, double resolution);
double AverageEntropyRayGain(const std::vector<double>& probabilities);  // 0 for no voxel
double RearSideRayGain(bool hit_occupied, bool next_unobserved);

struct ExplorationGainOptions {
  ViewGain gain = ViewGain::kUnobserved;  // not kPaper
  GainRays rays{4.0};                     // the 32 x 24 grid of the paper's cost, 4 m
  void Check() const;
};

// Thread safety: Evaluate may run from one thread at a time per evaluator (parallel inside);
// Rebuild must not run concurrently with it.
class ExplorationGainCost : public ViewCostEvaluator {
 public:
  ExplorationGainCost(const VoxelMap& map, const PinholeCamera& camera, const ExplorationGainOptions& options);
  // Follows the map after a change (a new dense snapshot).
  void Rebuild(const VoxelMap& map);
  std::vector<double> Evaluate(std::span<const Pose> poses) const override;
  std::size_t rays_per_view() const override { return grid_rays_.size(); }
  const PinholeCamera& camera() const override { return camera_; }
  // The mean per-ray gain of one view (1 - its cost).
  double Gain(const Pose& pose) const;
  double RayGain(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

 private:
  PinholeCamera camera_;
  ExplorationGainOptions options_;
  std::vector<Eigen::Vector3d> grid_rays_;
  std::unique_ptr<DenseStateGrid> grid_;
};

}  // namespace scenic
