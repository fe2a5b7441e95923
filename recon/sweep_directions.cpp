#include "recon/sweep_directions.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/features2d.hpp>

#include "recon/opencv_image.h"
#include "recon/plane_sweep.h"
#include "recon/triangulation.h"

namespace scenic {
namespace {

constexpr int kDrawsPerPlane = 300;

struct Described {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  // one row per keypoint
};

// The strongest keypoints of the image, sorted by response, then position (SIFT's own order
// depends on its threads), with their descriptors.
Described Keypoints(const GrayImage& image) {
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  std::vector<cv::KeyPoint> keypoints;
  sift->detect(opencv::AsMat(image), keypoints);
  std::sort(keypoints.begin(), keypoints.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    if (a.response != b.response) return a.response > b.response;
    if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
    if (a.pt.x != b.pt.x) return a.pt.x < b.pt.x;
    if (a.size != b.size) return a.size < b.size;
    return a.angle < b.angle;
  });
  if (keypoints.size() > std::size_t(kMaxKeypoints)) keypoints.resize(std::size_t(kMaxKeypoints));
  cv::Mat descriptors;
  if (!keypoints.empty()) sift->compute(opencv::AsMat(image), keypoints, descriptors);
  return {keypoints, descriptors};
}

// The fundamental matrix of the pair (right^T F left = 0 for pixels in homogeneous coordinates).
Eigen::Matrix3d Fundamental(const Pose& left, const Pose& right, const PinholeCamera& camera) {
  const Eigen::Matrix3d rotation = (right.rotation.conjugate() * left.rotation).toRotationMatrix();
  const Eigen::Vector3d t = right.rotation.conjugate() * (left.position - right.position);
  Eigen::Matrix3d cross;
  cross << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Eigen::Matrix3d k_inverse;
  k_inverse << 1 / camera.fx, 0, -camera.cx / camera.fx, 0, 1 / camera.fy, -camera.cy / camera.fy, 0, 0, 1;
  return k_inverse.transpose() * cross * rotation * k_inverse;
}

// A right keypoint on a left keypoint's epipolar line, its descriptor distance and triangulated point.
struct Candidate {
  int left, right;
  float distance;
  Eigen::Vector3d point;
};

Eigen::Vector2d Pixel(const cv::KeyPoint& k) { return {k.pt.x, k.pt.y}; }

// Every pair of keypoints within kMaxEpipolarDistance of the epipolar line whose point lies in front
// of both cameras at a depth in [min_depth, max_depth] along the left optical axis, in left then
// right keypoint order.
std::vector<Candidate> EpipolarCandidates(const Described& left, const Described& right, const Pose& left_pose,
                                          const Pose& right_pose, const PinholeCamera& camera, double min_depth,
                                          double max_depth) {
  const Eigen::Matrix3d f = Fundamental(left_pose, right_pose, camera);
  const Eigen::Vector3d left_axis = left_pose.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d right_axis = right_pose.rotation * Eigen::Vector3d::UnitZ();
  std::vector<Candidate> candidates;
  for (std::size_t i = 0; i < left.keypoints.size(); ++i) {
    const Eigen::Vector3d line = f * Pixel(left.keypoints[i]).homogeneous();
    const double scale = std::hypot(line.x(), line.y());
    if (!(scale > 0)) continue;
    for (std::size_t j = 0; j < right.keypoints.size(); ++j) {
      if (std::abs(line.dot(Pixel(right.keypoints[j]).homogeneous())) > kMaxEpipolarDistance * scale) continue;
      const auto point = TriangulatePixels(camera, left_pose, right_pose, Pixel(left.keypoints[i]), Pixel(right.keypoints[j]));
      if (!point) continue;
      const double depth = left_axis.dot(*point - left_pose.position);
      if (depth < min_depth || depth > max_depth || right_axis.dot(*point - right_pose.position) <= 0) continue;
      const float distance = float(cv::norm(left.descriptors.row(int(i)), right.descriptors.row(int(j))));
      candidates.push_back({int(i), int(j), distance, *point});
    }
  }
  return candidates;
}

// For each keypoint (left when by_left, else right), the nearest and second-nearest descriptor
// distances among its candidates, and the nearest's candidate index.
struct Nearest {
  float best = std::numeric_limits<float>::infinity(), second = std::numeric_limits<float>::infinity();
  int candidate = -1;
};

std::vector<Nearest> NearestOf(const std::vector<Candidate>& candidates, std::size_t keypoints, bool by_left) {
  std::vector<Nearest> nearest(keypoints);
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    Nearest& n = nearest[std::size_t(by_left ? candidates[c].left : candidates[c].right)];
    const float d = candidates[c].distance;
    if (d < n.best) n.second = n.best, n.best = d, n.candidate = int(c);
    else if (d < n.second) n.second = d;
  }
  return nearest;
}

// The plane (unit normal, offset: n^T x = offset) of least squares through the points.
std::pair<Eigen::Vector3d, double> FitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<std::size_t>& which) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const std::size_t i : which) mean += points[i];
  mean /= double(which.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const std::size_t i : which) scatter += (points[i] - mean) * (points[i] - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  const Eigen::Vector3d normal = solver.eigenvectors().col(0);  // the smallest eigenvalue's
  return {normal, normal.dot(mean)};
}

// The normal rounded to 1e-4 per coordinate (0.006 degrees), then normalised: SIFT's keypoints
// come from OpenCV's SIMD paths chosen for the CPU, whose last bits may differ between machines,
// and the families' planes should not.
Eigen::Vector3d Rounded(const Eigen::Vector3d& normal) {
  const Eigen::Vector3d rounded = (normal * 1e4).array().round() / 1e4;
  return rounded.normalized();
}

}  // namespace

std::vector<FeatureMatch> EpipolarFeatureMatches(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                                 const Pose& right_pose, const PinholeCamera& camera, double min_depth,
                                                 double max_depth) {
  if (left.width != right.width || left.height != right.height || left.width != camera.width ||
      left.height != camera.height || left.pixels.size() != std::size_t(left.width) * std::size_t(left.height) ||
      right.pixels.size() != left.pixels.size() || left.pixels.empty())
    throw std::invalid_argument("EpipolarFeatureMatches: need two images of the camera's size");
  if (!(min_depth > 0) || !(max_depth > min_depth))
    throw std::invalid_argument("EpipolarFeatureMatches: need depths 0 < min_depth < max_depth");
  const Described left_features = Keypoints(left), right_features = Keypoints(right);
  const std::vector<Candidate> candidates =
      EpipolarCandidates(left_features, right_features, left_pose, right_pose, camera, min_depth, max_depth);
  const std::vector<Nearest> by_left = NearestOf(candidates, left_features.keypoints.size(), true);
  const std::vector<Nearest> by_right = NearestOf(candidates, right_features.keypoints.size(), false);
  std::vector<FeatureMatch> matches;
  for (const Nearest& n : by_left) {
    if (n.candidate < 0 || !(n.best < kMaxDescriptorRatio * n.second)) continue;  // an infinite second passes
    const Candidate& c = candidates[std::size_t(n.candidate)];
    if (by_right[std::size_t(c.right)].candidate != n.candidate) continue;  // not mutual
    matches.push_back({Pixel(left_features.keypoints[std::size_t(c.left)]),
                       Pixel(right_features.keypoints[std::size_t(c.right)]), c.point});
  }
  return matches;
}

std::vector<Eigen::Vector3d> DominantPlaneNormals(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& viewpoint,
                                                  const std::vector<Eigen::Vector3d>& excluded, int count, int min_inliers,
                                                  double tolerance) {
  if (count < 0) throw std::invalid_argument("DominantPlaneNormals: count must be >= 0");
  if (min_inliers < 3) throw std::invalid_argument("DominantPlaneNormals: min_inliers must be >= 3");
  if (!(tolerance > 0)) throw std::invalid_argument("DominantPlaneNormals: tolerance must be positive");
  std::vector<std::size_t> left(points.size());
  for (std::size_t i = 0; i < left.size(); ++i) left[i] = i;
  std::vector<double> distance(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) distance[i] = (points[i] - viewpoint).norm();
  const auto inliers_of = [&](const Eigen::Vector3d& normal, double offset) {
    std::vector<std::size_t> inliers;
    for (const std::size_t i : left)
      if (std::abs(normal.dot(points[i]) - offset) <= tolerance * distance[i]) inliers.push_back(i);
    return inliers;
  };
  std::mt19937 random(1);  // read raw, so that every standard library draws the same
  std::vector<Eigen::Vector3d> found, taken = excluded;
  while (int(found.size()) < count && left.size() >= std::size_t(min_inliers)) {
    std::vector<std::size_t> best;
    for (int draw = 0; draw < kDrawsPerPlane; ++draw) {
      const std::size_t a = left[random() % left.size()], b = left[random() % left.size()], c = left[random() % left.size()];
      const Eigen::Vector3d normal = (points[b] - points[a]).cross(points[c] - points[a]);
      if (!(normal.norm() > 1e-12)) continue;  // repeated or collinear points
      std::vector<std::size_t> inliers = inliers_of(normal.normalized(), normal.normalized().dot(points[a]));
      if (inliers.size() > best.size()) best = std::move(inliers);
    }
    if (best.size() < std::size_t(min_inliers)) break;
    auto [normal, offset] = FitPlane(points, best);
    std::vector<std::size_t> refined = inliers_of(normal, offset);
    if (refined.size() >= std::size_t(min_inliers)) best = std::move(refined);
    std::tie(normal, offset) = FitPlane(points, best);
    if (normal.dot(viewpoint) > offset) normal = -normal;  // away from the viewpoint
    normal = Rounded(normal);
    const bool is_new = std::all_of(taken.begin(), taken.end(), [&](const Eigen::Vector3d& t) { return normal.dot(t) < kFamilySeparationCos; });
    if (is_new) found.push_back(normal);
    taken.push_back(normal);
    std::vector<std::size_t> remaining;
    std::set_difference(left.begin(), left.end(), best.begin(), best.end(), std::back_inserter(remaining));
    left = std::move(remaining);
  }
  return found;
}

}  // namespace scenic
