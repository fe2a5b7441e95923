// What the SMC goal estimator scores particles with: a view cost C_view in [0, 1] per pose (its
// weight is 1 - C_view, eq. 1). The paper's cost (eqs. 2-4, raycast/nbv_cost.h) and the classic
// information gains (raycast/exploration_gain.h) both implement it.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "geometry/types.h"

namespace scenic {

class ViewCostEvaluator {
 public:
  virtual ~ViewCostEvaluator() = default;
  // C_view of every pose; deterministic for any thread count. A non-finite pose throws
  // std::invalid_argument naming its index, before any work.
  virtual std::vector<double> Evaluate(std::span<const Pose> poses) const = 0;
  virtual std::size_t rays_per_view() const = 0;
  // The camera whose frustum (to camera.far) bounds what a view's cost depends on: the SMC
  // re-scores only particles whose frustum touches a changed voxel.
  virtual const PinholeCamera& camera() const = 0;
};

}  // namespace scenic
