// The sweeping directions of a pair (SweepPair): one family's sweep both ways with the left-right
// check (SweepFamily), merging families (MergeFamily), and the families the first sweep's depths
// suggest (IsNewFamily, DominantNormals).
#include "recon/plane_sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "recon/pair_reconstruction.h"
#include "recon/perspective_warp.h"
#include "recon/plane_sweep_internal.h"
#include "recon/rectified_stereo.h"
#include "recon/sweep_directions.h"

namespace scenic {

using namespace plane_sweep_detail;

namespace {

// The point at `depth` along the optical axis on pixel p of camera `from`, in camera `to`'s frame.
Eigen::Vector3d InCamera(const Pose& from, const Pose& to, const PinholeCamera& camera, const Eigen::Vector2d& p, double depth) {
  return to.WorldToCamera(from.CameraToWorld(depth * camera.PixelToRay(p.x(), p.y())));
}

// The depth the left-right check reads from the sweep from the right camera at grid pixel k: its
// match's where it matched; its best plane's (PlaneSweep::best_depth) where it refused the pixel
// at the photometric check alone (kNoMatch), as SGBM's check reads the winners of its right
// disparities; none where it refused it as ambiguous, at its range's end or at an occlusion edge,
// the refusals that mark an occlusion or a doubt (read there too, Middlebury's Aloe kept 1.03 % of
// the sweep's points beyond 4 sigma instead of 0.19 %). best_depth is the family's own: the check
// runs before MergeFamily, which does not carry it.
float CheckDepth(const PlaneSweep& sweep, std::size_t k) {
  if (sweep.status[k] == SweepStatus::kMatched) return sweep.depth[k];
  return sweep.status[k] == SweepStatus::kNoMatch ? sweep.best_depth[k] : NAN;
}

// The depth along the optical axis at pixel q, bilinear from the four grid pixels around it
// (CheckDepth) when all four have one and they lie within 2 % of each other (a sample across a
// depth edge is none).
std::optional<double> DepthAt(const PlaneSweep& sweep, const Eigen::Vector2d& q) {
  const double x = (q.x() - sweep.stride / 2) / sweep.stride, y = (q.y() - sweep.stride / 2) / sweep.stride;
  if (!(x >= 0 && y >= 0 && x <= sweep.columns - 1 && y <= sweep.rows - 1)) return std::nullopt;
  const int i = std::min(int(x), sweep.columns - 2), j = std::min(int(y), sweep.rows - 2);
  const double fx = x - i, fy = y - j;
  double lo = INFINITY, hi = 0, value = 0;
  for (int dj = 0; dj < 2; ++dj)
    for (int di = 0; di < 2; ++di) {
      const std::size_t k = std::size_t(j + dj) * std::size_t(sweep.columns) + std::size_t(i + di);
      const double d = CheckDepth(sweep, k);
      if (!std::isfinite(d)) return std::nullopt;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
      value += (di ? fx : 1 - fx) * (dj ? fy : 1 - fy) * d;
    }
  if (hi > 1.02 * lo) return std::nullopt;
  return value;
}

// The depths, in the right camera, of the left sweep's matches, widened by 25 % each way (the
// right sweep's range); nullopt when nothing matched.
std::optional<std::pair<double, double>> RightDepths(const PlaneSweep& sweep, const Pose& left_pose, const Pose& right_pose,
                                                     const PinholeCamera& camera) {
  double lo = INFINITY, hi = 0;
  for (int j = 0; j < sweep.rows; ++j)
    for (int i = 0; i < sweep.columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i);
      if (sweep.status[k] != SweepStatus::kMatched) continue;
      const double z = InCamera(left_pose, right_pose, camera, sweep.Pixel(i, j).cast<double>(), sweep.depth[k]).z();
      if (!(z > 0)) continue;
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  if (!(hi > 0)) return std::nullopt;
  return std::pair{std::max(lo / 1.25, 1e-3), hi * 1.25};
}

// The left-right check: a left match stands when the right sweep's depth at its right pixel leads
// back to within max_diff pixels of it; otherwise kInconsistent.
void CheckLeftRight(const PlaneSweep& right_sweep, const Pose& left_pose, const Pose& right_pose,
                    const PinholeCamera& camera, double max_diff, PlaneSweep* sweep) {
  for (int j = 0; j < sweep->rows; ++j)
    for (int i = 0; i < sweep->columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep->columns) + std::size_t(i);
      if (sweep->status[k] != SweepStatus::kMatched) continue;
      const Eigen::Vector2d p = sweep->Pixel(i, j).cast<double>();
      const Eigen::Vector3d in_right = InCamera(left_pose, right_pose, camera, p, sweep->depth[k]);
      bool consistent = false;
      if (in_right.z() > 0) {
        const Eigen::Vector2d q = camera.Project(in_right);
        if (const auto z = DepthAt(right_sweep, q)) {
          const Eigen::Vector3d back = InCamera(right_pose, left_pose, camera, q, *z);
          consistent = back.z() > 0 && (camera.Project(back) - p).norm() <= max_diff;
        }
      }
      if (!consistent) {
        sweep->status[k] = SweepStatus::kInconsistent;
        sweep->depth[k] = NAN;
      }
    }
}

}  // namespace

PlaneSweep SweepFamily(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                       const PinholeCamera& camera, double min_depth, double max_depth, int stride, const SweepRules& rules,
                       const PlaneSweepOptions& options, const std::optional<Eigen::Vector3d>& world_normal) {
  if (left.width != right.width || left.height != right.height || left.width != camera.width || left.height != camera.height)
    throw std::invalid_argument("plane sweep: both images must have the camera's size");
  if (stride < 1 || rules.radius < 1) throw std::invalid_argument("plane sweep: stride and radius must be >= 1");
  options.Check();
  if (!(min_depth > 0 && max_depth > min_depth)) throw std::invalid_argument("plane sweep: need 0 < min_depth < max_depth");
  const auto in_camera = [&](const Pose& pose) -> Eigen::Vector3d {
    return world_normal ? Eigen::Vector3d(pose.rotation.conjugate() * *world_normal) : Eigen::Vector3d::UnitZ();
  };
  PlaneSweep sweep =
      SweepOneWay(left, right, left_pose, right_pose, camera, in_camera(left_pose), min_depth, max_depth, stride, rules, options);
  if (options.left_right_max_diff <= 0) return sweep;
  const auto range = RightDepths(sweep, left_pose, right_pose, camera);
  if (!range) return sweep;  // nothing matched: nothing to check
  const PlaneSweep back = SweepOneWay(right, left, right_pose, left_pose, camera, in_camera(right_pose), range->first,
                                      range->second, stride, rules, options);
  CheckLeftRight(back, left_pose, right_pose, camera, options.left_right_max_diff, &sweep);
  sweep.planes_swept += back.planes_swept;
  return sweep;
}

void MergeFamily(const PlaneSweep& other, const Pose& left_pose, const Pose& right_pose, const PinholeCamera& camera,
                 double agreement, PlaneSweep* merged) {
  if (other.columns != merged->columns || other.rows != merged->rows || other.stride != merged->stride ||
      other.status.size() != merged->status.size())
    throw std::invalid_argument("MergeFamily: the sweeps must be of one grid");
  const auto right_pixel = [&](const PlaneSweep& s, std::size_t k) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector2i p = s.Pixel(int(k % std::size_t(s.columns)), int(k / std::size_t(s.columns)));
    const Eigen::Vector3d x = InCamera(left_pose, right_pose, camera, p.cast<double>(), s.depth[k]);
    if (!(x.z() > 0)) return std::nullopt;
    return camera.Project(x);
  };
  const auto refuse = [&](std::size_t k, SweepStatus why) {
    merged->status[k] = why;
    merged->depth[k] = NAN;
  };
  for (std::size_t k = 0; k < merged->status.size(); ++k) {
    const SweepStatus mine = merged->status[k], theirs = other.status[k];
    if (mine == SweepStatus::kAmbiguous || mine == SweepStatus::kFamiliesDisagree) continue;  // refused for good
    if (theirs == SweepStatus::kAmbiguous) {
      refuse(k, SweepStatus::kAmbiguous);
      continue;
    }
    if (theirs != SweepStatus::kMatched) continue;
    if (mine == SweepStatus::kMatched) {
      const auto a = right_pixel(*merged, k), b = right_pixel(other, k);
      if (!a || !b || (*a - *b).norm() > agreement) {
        refuse(k, SweepStatus::kFamiliesDisagree);
        continue;
      }
      if (!(other.score[k] > merged->score[k])) continue;  // the first family on a tie
    }
    merged->status[k] = SweepStatus::kMatched;
    merged->depth[k] = other.depth[k];
    merged->score[k] = other.score[k];
    merged->plane_score[k] = other.plane_score[k];
    merged->normal[k] = other.normal[k] == Eigen::Vector3f::Zero() ? other.plane_normal.cast<float>() : other.normal[k];
  }
}

bool IsNewFamily(const Eigen::Vector3d& world_normal, const Pose& left_pose, const PinholeCamera& camera) {
  const Eigen::Vector3d n = left_pose.rotation.conjugate() * world_normal;
  if (n.z() >= kFamilySeparationCos) return false;  // the fronto-parallel family, nearly
  // n^T ray is affine in the pixel (ray z = 1): its largest value over the image is at a corner.
  for (const double u : {0.0, camera.width - 1.0})
    for (const double v : {0.0, camera.height - 1.0})
      if (n.dot(camera.PixelToRay(u, v)) >= kMinFacing) return true;
  return false;
}

std::vector<Eigen::Vector3d> DominantNormals(const PlaneSweep& sweep, const Pose& left_pose, const PinholeCamera& camera,
                                             const std::vector<Eigen::Vector3d>& excluded, int count, int min_support) {
  std::vector<std::size_t> matched;
  for (std::size_t k = 0; k < sweep.status.size(); ++k)
    if (sweep.status[k] == SweepStatus::kMatched) matched.push_back(k);
  constexpr std::size_t kMaxNormals = 4000;
  const std::size_t step = std::max<std::size_t>(1, (matched.size() + kMaxNormals - 1) / kMaxNormals);
  std::vector<Eigen::Vector3d> normals;  // world frame
  for (std::size_t m = 0; m < matched.size(); m += step) {
    const int i = int(matched[m] % std::size_t(sweep.columns)), j = int(matched[m] / std::size_t(sweep.columns));
    if (const auto n = FittedNormal(sweep, sweep.depth, camera, i, j, 2)) normals.push_back(left_pose.rotation * *n);
  }
  const double cluster = std::cos(10 * M_PI / 180), apart = kFamilySeparationCos;
  std::vector<Eigen::Vector3d> taken = excluded;
  taken.push_back(left_pose.rotation * Eigen::Vector3d::UnitZ());
  const auto far_from_taken = [&](const Eigen::Vector3d& d) {
    return std::all_of(taken.begin(), taken.end(), [&](const Eigen::Vector3d& t) { return d.dot(t) < apart; });
  };
  // Candidate directions: a Fibonacci sphere (deterministic, evenly spread; ~4.5 degrees apart).
  constexpr int kCandidates = 2000;
  std::vector<Eigen::Vector3d> candidates;
  for (int c = 0; c < kCandidates; ++c) {
    const double z = 1 - (2 * c + 1) / double(kCandidates), r = std::sqrt(1 - z * z);
    const double phi = c * M_PI * (3 - std::sqrt(5.0));
    candidates.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  std::vector<std::uint8_t> used(normals.size(), 0);
  std::vector<Eigen::Vector3d> found;
  for (int round = 0; int(found.size()) < count && round < 4 * count; ++round) {
    int best = -1, best_support = 0;
    for (int c = 0; c < kCandidates; ++c) {
      if (!far_from_taken(candidates[std::size_t(c)])) continue;
      int support = 0;
      for (std::size_t n = 0; n < normals.size(); ++n) support += !used[n] && normals[n].dot(candidates[std::size_t(c)]) >= cluster;
      if (support > best_support) best = c, best_support = support;
    }
    if (best < 0 || best_support < min_support) break;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t n = 0; n < normals.size(); ++n)
      if (!used[n] && normals[n].dot(candidates[std::size_t(best)]) >= cluster) mean += normals[n];
    const Eigen::Vector3d direction = mean.normalized();
    // The refined direction may have drifted towards one already taken: then it is no new family
    // (its support is spent all the same, so that the next round looks elsewhere).
    if (far_from_taken(direction)) found.push_back(direction);
    for (std::size_t n = 0; n < normals.size(); ++n) used[n] = used[n] || normals[n].dot(direction) >= apart;
    taken.push_back(direction);
  }
  return found;
}

PlaneSweep SweepPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                     const PinholeCamera& camera, double min_depth, double max_depth, int stride, const SweepRules& rules,
                     const PlaneSweepOptions& options) {
  PlaneSweep sweep =
      SweepFamily(left, right, left_pose, right_pose, camera, min_depth, max_depth, stride, rules, options, std::nullopt);
  const auto enough = [&] {
    if (options.enough_matches == 0) return false;
    return std::size_t(std::count(sweep.status.begin(), sweep.status.end(), SweepStatus::kMatched)) >= options.enough_matches;
  };
  const auto add_family = [&](const Eigen::Vector3d& normal) {
    const PlaneSweep family =
        SweepFamily(left, right, left_pose, right_pose, camera, min_depth, max_depth, stride, rules, options, normal);
    MergeFamily(family, left_pose, right_pose, camera, options.family_agreement, &sweep);
    sweep.planes_swept += family.planes_swept;
    ++sweep.families;
  };
  for (const Eigen::Vector3d& normal : options.world_normals) {
    if (enough()) return sweep;
    if (IsNewFamily(normal, left_pose, camera)) add_family(normal);
  }
  std::vector<Eigen::Vector3d> excluded = options.world_normals;
  if (options.feature_families > 0 && !enough()) {
    std::vector<Eigen::Vector3d> points;
    for (const FeatureMatch& m : EpipolarFeatureMatches(left, right, left_pose, right_pose, camera, min_depth, max_depth))
      points.push_back(m.point);
    std::vector<Eigen::Vector3d> not_new = excluded;
    not_new.push_back(left_pose.rotation * Eigen::Vector3d::UnitZ());  // the fronto-parallel family
    for (const Eigen::Vector3d& normal :
         DominantPlaneNormals(points, left_pose.position, not_new, options.feature_families,
                              options.min_feature_plane_points, options.feature_plane_tolerance)) {
      if (enough()) return sweep;
      excluded.push_back(normal);
      if (IsNewFamily(normal, left_pose, camera)) add_family(normal);
    }
  }
  if (options.estimated_families == 0 || enough()) return sweep;
  for (const Eigen::Vector3d& normal :
       DominantNormals(sweep, left_pose, camera, excluded, options.estimated_families, options.min_family_support)) {
    if (enough()) break;
    add_family(normal);
  }
  return sweep;
}

}  // namespace scenic
