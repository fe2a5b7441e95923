// What the parts of the plane sweep share (plane_sweep.cpp, plane_sweep_checks.cpp,
// plane_sweep_families.cpp, plane_sweep_window.cpp); not part of the public interface. Each
// function's full description is at its definition.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "recon/gray_image.h"
#include "recon/plane_sweep.h"

namespace scenic::plane_sweep_detail {

constexpr double kFlatVariance = 1e-6;  // gray levels^2, as PatchZncc

// One direction of the sweep: the planes, the coarse pass and its tiles, the sweep (plane_sweep.cpp).
PlaneSweep SweepOneWay(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                       const PinholeCamera& camera, const Eigen::Vector3d& normal, double min_depth, double max_depth,
                       int stride, const SweepRules& rules, const PlaneSweepOptions& options);

// The slanted window's plane at grid pixel (i, j) from the candidates' depths (plane_sweep_checks.cpp).
std::optional<Eigen::Vector3d> FittedNormal(const PlaneSweep& sweep, const std::vector<float>& depth,
                                            const PinholeCamera& camera, int i, int j, int radius);

// The photometric check of each candidate at its sub-plane depth, then on its slanted window's
// plane (plane_sweep_checks.cpp).
void CheckAtSubPlaneDepth(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                          const PinholeCamera& camera, const SweepRules& rules, int slant_radius, PlaneSweep* sweep,
                          std::vector<double>* plane_index);

// The occlusion rule on the sweep's grid (plane_sweep_checks.cpp).
void RefuseOcclusionEdges(const std::vector<double>& plane_index, const SweepRules& rules, const PlaneSweepOptions& options,
                          PlaneSweep* sweep);

}  // namespace scenic::plane_sweep_detail
