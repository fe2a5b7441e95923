#include "raycast/exploration_gain.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <tbb/parallel_for.h>

#include "geometry/option_check.h"
#include "raycast/nbv_cost.h"

namespace scenic {

const char* ToString(ViewGain gain) {
  switch (gain) {
    case ViewGain::kPaper: return "paper";
    case ViewGain::kUnobserved: return "unobserved";
    case ViewGain::kEntropy: return "entropy";
    case ViewGain::kRearSide: return "rear-side";
  }
  return "?";
}

std::optional<ViewGain> ParseViewGain(std::string_view name) {
  for (ViewGain g : {ViewGain::kPaper, ViewGain::kUnobserved, ViewGain::kEntropy, ViewGain::kRearSide})
    if (name == ToString(g)) return g;
  return std::nullopt;
}

std::string ViewGainNames() { return "paper, unobserved, entropy, rear-side"; }

double OccupancyEntropy(double p) {
  if (!(p > 0 && p < 1)) return 0.0;
  return -p * std::log2(p) - (1 - p) * std::log2(1 - p);
}

double UnobservedRayGain(std::uint32_t unobserved_voxels, double range, double resolution) {
  return std::min(1.0, double(unobserved_voxels) / std::max(1.0, range / resolution));
}

double AverageEntropyRayGain(const std::vector<double>& probabilities) {
  if (probabilities.empty()) return 0.0;
  double sum = 0;
  for (double p : probabilities) sum += OccupancyEntropy(p);
  return sum / double(probabilities.size());
}

double RearSideRayGain(bool hit_occupied, bool next_unobserved) { return hit_occupied && next_unobserved ? 1.0 : 0.0; }

void ExplorationGainOptions::Check() const {
  const OptionCheckFailure fail("ExplorationGainOptions");
  if (gain == ViewGain::kPaper) fail("gain", ToString(gain), "must be an information gain (the paper's cost is NbvCostEvaluator)");
  rays.Check();
}

ExplorationGainCost::ExplorationGainCost(const VoxelMap& map, const PinholeCamera& camera,
                                         const ExplorationGainOptions& options)
    : camera_(camera), options_(options) {
  options_.Check();
  camera_.Check();
  grid_rays_ = CameraRayGrid(camera_, options_.rays.rays_x, options_.rays.rays_y);
  Rebuild(map);
}

void ExplorationGainCost::Rebuild(const VoxelMap& map) {
  grid_ = std::make_unique<DenseStateGrid>(map, 2, options_.gain == ViewGain::kEntropy);
}

double ExplorationGainCost::RayGain(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
  const DenseStateGrid& grid = *grid_;
  switch (options_.gain) {
    case ViewGain::kUnobserved:
      return UnobservedRayGain(MarchRay(grid, origin, direction, options_.rays.range).unobserved, options_.rays.range, grid.resolution());
    case ViewGain::kEntropy: {
      thread_local std::vector<double> probabilities;  // reused: this runs for every ray of every view
      probabilities.clear();
      WalkRay(grid, origin, direction, options_.rays.range, [&](int x, int y, int z, VoxelState state) {
        if (state == VoxelState::kOccupied) return false;
        probabilities.push_back(grid.Probability(x, y, z));
        return true;
      });
      return AverageEntropyRayGain(probabilities);
    }
    case ViewGain::kRearSide: {
      bool hit = false, behind_unobserved = false;
      WalkRay(grid, origin, direction, options_.rays.range + grid.resolution(), [&](int, int, int, VoxelState state) {
        if (hit) {  // the voxel right behind the surface
          behind_unobserved = state == VoxelState::kUnobserved;
          return false;
        }
        hit = state == VoxelState::kOccupied;
        return true;
      });
      return RearSideRayGain(hit, behind_unobserved);
    }
    case ViewGain::kPaper: break;
  }
  throw std::logic_error("ExplorationGainCost: the paper's cost is not a gain");
}

double ExplorationGainCost::Gain(const Pose& pose) const {
  const Eigen::Matrix3d rotation = pose.rotation.toRotationMatrix();
  double sum = 0;
  for (const Eigen::Vector3d& g : grid_rays_) sum += RayGain(pose.position, rotation * g);
  return sum / double(grid_rays_.size());
}

std::vector<double> ExplorationGainCost::Evaluate(std::span<const Pose> poses) const {
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!poses[i].IsFinite()) throw std::invalid_argument("ExplorationGainCost: poses[" + std::to_string(i) + "] is not finite");
  std::vector<double> costs(poses.size());
  tbb::parallel_for(std::size_t(0), poses.size(), [&](std::size_t i) { costs[i] = 1.0 - Gain(poses[i]); });
  return costs;
}

}  // namespace scenic
