// The stereo-pair cost of section 3.3.2 (eqs. 5-9): how far two views are from an ideal stereo
// pair trained on the map's geometry. Each term is a function of its own.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "geometry/types.h"
#include "geometry/voxel_map.h"

namespace scenic {

struct StereoCostOptions {
  double alpha = 3.0;   // eq. 5: d_LI = d_RI = alpha d_B
  double sigma_baseline = 1.0;     // sigma_1 of eq. 9 (C_B)
  double sigma_vergence = 1.0;     // sigma_2 (C_beta)
  double sigma_intersection = 1.0; // sigma_3 (C_T)
  // Cost of a pair whose principal rays are parallel, meet behind a camera, or whose baseline
  // is zero: finite, and larger than any non-degenerate configuration is likely to cost.
  double degenerate_cost = 100.0;
  void Check() const;  // throws std::invalid_argument naming the field
};

// I, the "intersection" of the principal rays c_L + s r_L and c_R + t r_R: the midpoint of their
// closest points. nullopt when the rays are parallel or the closest points lie behind either
// camera (s < 0 or t < 0: diverging rays).
std::optional<Eigen::Vector3d> PrincipalRayIntersection(const Pose& left, const Pose& right);

// Eq. 6: C_B = |d_LI - a d_B| / (a d_B) + |d_RI - a d_B| / (a d_B) + |d_LI - d_RI| / d_B; zero for an
// ideal pair (eq. 5). Precondition: d_B > 0.
double BaselineCost(double d_li, double d_ri, double d_b, double alpha);

// The implied vergence angle of eq. 5: a triangle with sides d_LI = d_RI = alpha d_B has the angle
// beta = acos(1 - 1 / (2 alpha^2)) at I.
double IdealVergence(double alpha);

// C_beta, which the paper names but does not write (design.md): the deviation of the vergence
// angle at I (between the rays from I to the two cameras) from beta, normalised by beta:
// C_beta = |angle - beta| / beta.
double VergenceCost(const Eigen::Vector3d& c_left, const Eigen::Vector3d& c_right, const Eigen::Vector3d& i,
                    double alpha);

// Eq. 7: C_T = acos(|r_L . r_LI| / (|r_L| |r_LI|)) + acos(|r_R . r_RI| / (|r_R| |r_RI|)); zero when the
// principal rays meet at I.
double IntersectionCost(const Eigen::Vector3d& r_left, const Eigen::Vector3d& r_li, const Eigen::Vector3d& r_right,
                        const Eigen::Vector3d& r_ri);

// Eq. 8: C_G = acos(|r_LI . r_LG| / (|r_LI| |r_LG|)) + acos(|r_RI . r_RG| / (|r_RI| |r_RG|)), with G the
// closest occupied voxel to I.
double GeometryCost(const Eigen::Vector3d& r_li, const Eigen::Vector3d& r_lg, const Eigen::Vector3d& r_ri,
                    const Eigen::Vector3d& r_rg);

struct StereoCostTerms {
  bool degenerate = false;  // parallel or diverging rays, or zero baseline: total = degenerate_cost
  Eigen::Vector3d intersection = Eigen::Vector3d::Zero();
  double baseline = 0, vergence = 0, intersection_angles = 0, geometry = 0;
  bool has_geometry = false;  // false when the map has no occupied voxel: C_G = 0 (documented)
  double total = 0;
};

// Eq. 9: C(L, R) = sigma_1 C_B + sigma_2 C_beta + sigma_3 C_T + C_G. With no occupied voxel in the
// map, C_G = 0: there is no geometry to train the pair on yet, and every pair is treated alike.
StereoCostTerms StereoPairCost(const Pose& left, const Pose& right, const VoxelMap& map,
                               const StereoCostOptions& options = {});

}  // namespace scenic
