#include "geometry/types.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "geometry/option_check.h"

namespace scenic {
namespace {

void RequireFinite(double value, const char* name) {
  if (!std::isfinite(value)) {
    std::ostringstream message;
    message << name << " must be finite, got " << value;
    throw std::invalid_argument(message.str());
  }
}

}  // namespace

Pose Pose::FromPositionYawPitch(const Eigen::Vector3d& position, double yaw, double pitch) {
  RequireFinite(position.x(), "position.x");
  RequireFinite(position.y(), "position.y");
  RequireFinite(position.z(), "position.z");
  RequireFinite(yaw, "yaw");
  RequireFinite(pitch, "pitch");
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const double cp = std::cos(pitch), sp = std::sin(pitch);
  // Columns are the camera axes in world coordinates: +X right, +Y down, +Z forward.
  const Eigen::Vector3d forward(cp * cy, cp * sy, sp);
  const Eigen::Vector3d right(sy, -cy, 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_camera;
  world_from_camera << right, down, forward;
  Pose pose;
  pose.rotation = Eigen::Quaterniond(world_from_camera).normalized();
  pose.position = position;
  return pose;
}

Pose Pose::FromPositionQuaternion(const Eigen::Vector3d& position, double w, double x, double y,
                                  double z, double norm_tolerance) {
  RequireFinite(position.x(), "position.x");
  RequireFinite(position.y(), "position.y");
  RequireFinite(position.z(), "position.z");
  RequireFinite(w, "quaternion.w");
  RequireFinite(x, "quaternion.x");
  RequireFinite(y, "quaternion.y");
  RequireFinite(z, "quaternion.z");
  const Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > norm_tolerance) {
    std::ostringstream message;
    message << "quaternion must have unit norm (tolerance " << norm_tolerance << "), got norm "
            << norm;
    throw std::invalid_argument(message.str());
  }
  Pose pose;
  pose.rotation = q.normalized();
  pose.position = position;
  return pose;
}

Eigen::Isometry3d Pose::WorldFromCamera() const {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  transform.linear() = rotation.toRotationMatrix();
  transform.translation() = position;
  return transform;
}

double Pose::Yaw() const {
  const Eigen::Vector3d axis = OpticalAxis();
  if (std::hypot(axis.x(), axis.y()) < 1e-12) {
    // Looking straight up or down: yaw is the direction of the image's "up" (-Y camera axis).
    const Eigen::Vector3d up = rotation * Eigen::Vector3d(0.0, -1.0, 0.0);
    return std::atan2(axis.z() > 0 ? -up.y() : up.y(), axis.z() > 0 ? -up.x() : up.x());
  }
  return std::atan2(axis.y(), axis.x());
}

double Pose::Pitch() const {
  const Eigen::Vector3d axis = OpticalAxis();
  return std::atan2(axis.z(), std::hypot(axis.x(), axis.y()));
}

Eigen::Vector4d Pose::QuaternionWxyz() const {
  return {rotation.w(), rotation.x(), rotation.y(), rotation.z()};
}

bool Pose::IsFinite() const {
  return position.allFinite() && rotation.coeffs().allFinite();
}

void PinholeCamera::Check() const {
  const OptionCheckFailure fail("PinholeCamera");
  if (!std::isfinite(fx) || fx <= 0) fail("fx", fx, "must be finite and positive");
  if (!std::isfinite(fy) || fy <= 0) fail("fy", fy, "must be finite and positive");
  if (!std::isfinite(cx)) fail("cx", cx, "must be finite");
  if (!std::isfinite(cy)) fail("cy", cy, "must be finite");
  if (width <= 0) fail("width", width, "must be positive");
  if (height <= 0) fail("height", height, "must be positive");
  if (!std::isfinite(near) || near < 0) fail("near", near, "must be finite and >= 0");
  if (!std::isfinite(far) || far <= near) fail("far", far, "must be finite and greater than near");
}

double PinholeCamera::HorizontalFov() const {
  return std::atan2(cx + 0.5, fx) + std::atan2(width - 0.5 - cx, fx);
}

std::string BoxText(const AlignedBox& box) {
  std::ostringstream text;
  text << box.min.x() << ',' << box.min.y() << ',' << box.min.z() << ',' << box.max.x() << ',' << box.max.y() << ',' << box.max.z();
  return text.str();
}

}  // namespace scenic
