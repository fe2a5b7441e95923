#include "planning/state_space.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "geometry/option_check.h"

namespace scenic {

const char* ToString(StateSpace space) {
  switch (space) {
    case StateSpace::kYaw: return "yaw";
    case StateSpace::kSe2: return "se2";
    case StateSpace::kSe3: return "se3";
  }
  return "?";
}

StateSpace StateSpaceFromString(const std::string& name) {
  if (name == "yaw") return StateSpace::kYaw;
  if (name == "se2") return StateSpace::kSe2;
  if (name == "se3") return StateSpace::kSe3;
  throw std::invalid_argument("unknown state space '" + name + "' (use yaw, se2 or se3)");
}

void StateSpaceOptions::Check() const {
  const OptionCheckFailure fail("StateSpaceOptions");
  if (!std::isfinite(se2_height)) fail("se2_height", se2_height, "must be finite");
  if (!(max_pitch >= 0 && max_pitch < M_PI / 2)) fail("max_pitch", max_pitch, "must be in [0, pi/2)");
}

Pose RandomPose(const StateSpaceOptions& options, const Eigen::Vector3d& position, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> yaw(-M_PI, M_PI);
  Eigen::Vector3d p = position;
  double pitch = 0;
  if (options.space == StateSpace::kSe2) p.z() = options.se2_height;
  if (options.space == StateSpace::kSe3) {
    std::uniform_real_distribution<double> pitch_distribution(-options.max_pitch, options.max_pitch);
    pitch = pitch_distribution(*rng);
  }
  const double y = yaw(*rng);
  return Pose::FromPositionYawPitch(p, y, pitch);
}

Pose PerturbPose(const StateSpaceOptions& options, const Pose& pose, double sigma_position, double sigma_yaw,
                 double sigma_pitch, std::mt19937_64* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d p = pose.position;
  p.x() += sigma_position * normal(*rng);
  p.y() += sigma_position * normal(*rng);
  const double dz = sigma_position * normal(*rng);
  if (options.space != StateSpace::kSe2) p.z() += dz;
  const double yaw = std::remainder(pose.Yaw() + sigma_yaw * normal(*rng), 2 * M_PI);
  double pitch = 0;
  const double dp = sigma_pitch * normal(*rng);
  if (options.space == StateSpace::kSe3) pitch = std::clamp(pose.Pitch() + dp, -options.max_pitch, options.max_pitch);
  return Pose::FromPositionYawPitch(p, yaw, pitch);
}

}  // namespace scenic

namespace scenic {

double PoseDistance(const Pose& a, const Pose& b, double rotation_weight) {
  return (a.position - b.position).norm() + rotation_weight * a.rotation.angularDistance(b.rotation);
}

Pose InterpolatePose(const StateSpaceOptions& options, const Pose& a, const Pose& b, double t) {
  const Eigen::Vector3d p = a.position + t * (b.position - a.position);
  const Eigen::Quaterniond q = a.rotation.slerp(t, b.rotation).normalized();
  Pose slerped;
  slerped.rotation = q;
  slerped.position = p;
  double pitch = 0;
  if (options.space == StateSpace::kSe3) pitch = std::clamp(slerped.Pitch(), -options.max_pitch, options.max_pitch);
  Eigen::Vector3d position = p;
  if (options.space == StateSpace::kSe2) position.z() = options.se2_height;
  return Pose::FromPositionYawPitch(position, slerped.Yaw(), pitch);
}

}  // namespace scenic
