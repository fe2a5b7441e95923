// Basic geometric types shared by every stage: camera poses and the pinhole camera.
//
// Conventions (design.md): metres and radians; right-handed world with Z up; the camera looks
// along its +Z axis with +X right and +Y down (OpenCV); a Pose maps camera coordinates to world
// coordinates (camera-to-world, "world_from_camera"). Quaternions are (w, x, y, z) at interfaces.
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace scenic {

// A camera pose, camera to world: x_world = rotation * x_camera + position.
// Invariant: `rotation` is a unit quaternion and `position` is finite (checked by the factory
// functions; a default-constructed Pose is the identity).
struct Pose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();

  // Pose at `position` looking horizontally along world direction `yaw` (0 = +X, pi/2 = +Y),
  // tilted up by `pitch` (positive looks up), roll 0. Throws std::invalid_argument on NaN/inf.
  static Pose FromPositionYawPitch(const Eigen::Vector3d& position, double yaw, double pitch = 0.0);

  // Pose from position and quaternion (w, x, y, z). The quaternion must have unit norm within
  // `norm_tolerance` (it is then renormalised); anything else throws std::invalid_argument.
  static Pose FromPositionQuaternion(const Eigen::Vector3d& position, double w, double x, double y,
                                     double z, double norm_tolerance = 1e-6);

  // Camera-to-world rigid transform.
  Eigen::Isometry3d WorldFromCamera() const;
  Eigen::Vector3d CameraToWorld(const Eigen::Vector3d& x_camera) const {
    return rotation * x_camera + position;
  }
  Eigen::Vector3d WorldToCamera(const Eigen::Vector3d& x_world) const {
    return rotation.conjugate() * (x_world - position);
  }
  // Unit viewing direction (camera +Z) in world coordinates.
  Eigen::Vector3d OpticalAxis() const { return rotation * Eigen::Vector3d::UnitZ(); }
  // Yaw and pitch of the optical axis (inverse of FromPositionYawPitch when roll is 0).
  double Yaw() const;
  double Pitch() const;
  // Quaternion as (w, x, y, z).
  Eigen::Vector4d QuaternionWxyz() const;

  bool IsFinite() const;
};

// Pinhole intrinsics plus the depth range the camera senses. Pixel (u, v) has its centre at
// integer coordinates; the ray through (u, v) is ((u - cx) / fx, (v - cy) / fy, 1).
struct PinholeCamera {
  double fx = 554.2562584220407;  // 60 degrees horizontal field of view at 640 px
  double fy = 554.2562584220407;
  double cx = 319.5;
  double cy = 239.5;
  int width = 640;
  int height = 480;
  double near = 0.1;  // metres: nothing closer is sensed
  double far = 8.0;   // metres: nothing farther is sensed

  // Throws std::invalid_argument naming the field when a value is impossible (non-finite,
  // non-positive focal length or size, near < 0, far <= near).
  void Check() const;

  // Unnormalised ray direction in camera coordinates through pixel (u, v) (z = 1).
  Eigen::Vector3d PixelToRay(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  // Projects a camera-frame point with z > 0 to pixel coordinates.
  Eigen::Vector2d Project(const Eigen::Vector3d& x_camera) const {
    return {fx * x_camera.x() / x_camera.z() + cx, fy * x_camera.y() / x_camera.z() + cy};
  }
  double HorizontalFov() const;
};

// Axis-aligned box [min, max].
struct AlignedBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// "xmin,ymin,zmin,xmax,ymax,zmax", as --bounds takes it (for error messages).
std::string BoxText(const AlignedBox& box);

// Whether the box is finite with min < max on every axis (what a region or --bounds must be).
inline bool IsProperBox(const AlignedBox& box) {
  return box.min.allFinite() && box.max.allFinite() && (box.min.array() < box.max.array()).all();
}

// Whether `p` lies in the box, its faces included.
inline bool Contains(const AlignedBox& box, const Eigen::Vector3d& p) {
  return (p.array() >= box.min.array()).all() && (p.array() <= box.max.array()).all();
}

}  // namespace scenic
