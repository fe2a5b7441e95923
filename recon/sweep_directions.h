// Sweeping directions from sparse features, for the plane sweep's families
// (PlaneSweepOptions::feature_families). Gallup et al. 2007 ("Real-time plane-sweeping stereo with
// multiple sweeping directions") take the directions of their families from the sparse points of
// structure from motion. With both poses known, those points come from the pair itself: SIFT
// keypoints of the two images matched under the pair's epipolar geometry (EpipolarFeatureMatches),
// triangulated, and the normals of the planes most of them lie on (DominantPlaneNormals). A
// keypoint's descriptor is built on its own scale and orientation, so it matches across the
// foreshortening of a wide pair where the sweep's windows do not: the families it finds serve the
// pairs on which the fronto-parallel and horizontal families match too little for DominantNormals
// (which fits normals to the sweep's own matches) to find any.
//
// Deterministic: the keypoints are sorted (response, then position) before they are capped and
// described, the RANSAC draws from a fixed-seed generator read in a fixed order, and its normals
// are rounded (DominantPlaneNormals).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "recon/gray_image.h"

namespace scenic {

// One keypoint of each image matched, and its triangulated point (world frame).
struct FeatureMatch {
  Eigen::Vector2d left, right;  // pixels
  Eigen::Vector3d point;
};

constexpr int kMaxKeypoints = 2000;             // per image: the strongest SIFT responses
constexpr double kMaxEpipolarDistance = 1.5;    // pixels from the epipolar line in the right image
constexpr double kMaxDescriptorRatio = 0.7;     // Lowe's ratio, among a keypoint's epipolar candidates

// The SIFT keypoints of the left image matched to the right one: among the right keypoints within
// kMaxEpipolarDistance of the left keypoint's epipolar line whose triangulated point lies in front
// of both cameras at a depth in [min_depth, max_depth] along the left optical axis, the one of the
// nearest descriptor, when it is nearer than kMaxDescriptorRatio times the second (if any) and the
// left keypoint is in turn the nearest of the right one's candidates. Throws std::invalid_argument
// for images of different sizes or not the camera's, or a depth range that is not 0 < min < max.
std::vector<FeatureMatch> EpipolarFeatureMatches(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                                 const Pose& right_pose, const PinholeCamera& camera, double min_depth,
                                                 double max_depth);

// Up to `count` normals (unit, world frame, pointing away from `viewpoint`) of the planes the
// points lie on, by sequential RANSAC: 300 draws of three points per plane, a point within
// `tolerance` times its distance from the viewpoint of the plane is its inlier, the best plane is
// refitted to its inliers (least squares) and they are removed; planes with fewer than min_inliers
// end the search. A plane's normal within 20 degrees of an `excluded` normal or of one already found
// is no new direction (its points are removed all the same): a room's parallel boxes give one
// family (the separation is kFamilySeparationCos). The normals are rounded to 1e-4 per coordinate,
// then normalised (the keypoints' last bits depend on the SIMD path OpenCV picks for the CPU; the
// families should not). Throws std::invalid_argument for count < 0, min_inliers < 3 or
// tolerance <= 0.
std::vector<Eigen::Vector3d> DominantPlaneNormals(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& viewpoint,
                                                  const std::vector<Eigen::Vector3d>& excluded, int count, int min_inliers,
                                                  double tolerance);

}  // namespace scenic
