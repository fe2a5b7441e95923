// A fast "synthetic" pair sensor for tests and large sweeps: it skips matching. Given the
// ground-truth z-depth of both views (rendered by raycast/), it samples the left pixel grid,
// keeps the pixels whose surface point the right camera also sees, triangulates the exact
// correspondences with the same rules and the same covariance function as the image path, and
// perturbs each point by a draw from its covariance.
#pragma once

#include <cstdint>
#include <vector>

#include "recon/pair_reconstruction.h"

namespace scenic {

struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth;  // z-depth in metres, 0 = nothing
  float At(int u, int v) const { return depth[std::size_t(v) * std::size_t(width) + std::size_t(u)]; }
};

// Throws std::invalid_argument on inconsistent sizes or non-finite poses; degenerate pairs are
// reported as in ReconstructPair. Deterministic for a seed. `exact_points`, if given, receives
// each returned point's position before the perturbation (the ground truth).
ReconstructionResult SimulatePair(const DepthImage& left_depth, const DepthImage& right_depth, const Pose& left_pose,
                                  const Pose& right_pose, const PinholeCamera& camera,
                                  const ReconstructionOptions& options, std::uint64_t seed,
                                  std::vector<Eigen::Vector3d>* exact_points = nullptr);

}  // namespace scenic
