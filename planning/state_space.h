// The pose manifolds shared by the SMC goal estimator and the planners.
#pragma once

#include <random>
#include <string>

#include "geometry/types.h"

namespace scenic {

enum class StateSpace {
  kYaw,  // x, y, z, yaw; pitch and roll 0 (4-DoF, the offline default, section 4.1.1)
  kSe2,  // x, y at a fixed height, yaw (ground robots, section 5.1)
  kSe3,  // x, y, z with yaw and a pitch in [-max_pitch, max_pitch], roll 0
};
const char* ToString(StateSpace space);
StateSpace StateSpaceFromString(const std::string& name);  // "yaw", "se2", "se3"; throws otherwise

struct StateSpaceOptions {
  StateSpace space = StateSpace::kYaw;
  double se2_height = 1.0;       // metres: the camera height of an SE(2) robot
  double max_pitch = 0.7853981633974483;  // radians (45 degrees), SE(3) only
  void Check() const;            // throws std::invalid_argument naming the field
};

// A uniformly random orientation for the space at `position` (for SE(2) the height is forced).
Pose RandomPose(const StateSpaceOptions& options, const Eigen::Vector3d& position, std::mt19937_64* rng);

// The pose moved by gaussian noise: position (not the height in SE(2)) with sigma_position per
// axis, yaw with sigma_yaw, pitch with sigma_pitch in SE(3) (clamped to the range).
Pose PerturbPose(const StateSpaceOptions& options, const Pose& pose, double sigma_position, double sigma_yaw,
                 double sigma_pitch, std::mt19937_64* rng);

}  // namespace scenic

namespace scenic {

// Distance between poses used by the planners: |p_a - p_b| + rotation_weight * angle(q_a, q_b)
// (metres; rotation_weight in metres per radian). This is the |q_new - q_near| of eq. 10.
double PoseDistance(const Pose& a, const Pose& b, double rotation_weight);

// The pose a fraction t in [0, 1] of the way from a to b: position linearly, orientation along the
// shortest arc (quaternion slerp), re-projected onto the state space (yaw only, fixed height in
// SE(2), pitch clamped in SE(3)).
Pose InterpolatePose(const StateSpaceOptions& options, const Pose& a, const Pose& b, double t);

}  // namespace scenic
