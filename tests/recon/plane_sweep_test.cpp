#include "recon/plane_sweep.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "recon/pair_reconstruction.h"
#include "recon/rectified_stereo.h"
#include "recon_test_util.h"

namespace scenic {
namespace {

// Whether the whole window around p lies in the left image and maps inside the right one, in front
// of its camera (its four corners do: the region is convex).
bool WindowInside(const Eigen::Matrix3d& h, const Eigen::Vector2i& p, int r, const PinholeCamera& camera) {
  for (const int du : {-r, r})
    for (const int dv : {-r, r}) {
      const int u = p.x() + du, v = p.y() + dv;
      if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) return false;
      const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
      if (!(x.z() > 0)) return false;
      const double qx = x.x() / x.z(), qy = x.y() / x.z();
      if (!(qx >= 0 && qy >= 0 && qx <= camera.width - 1 && qy <= camera.height - 1)) return false;
    }
  return true;
}

// The homography of the window a matched grid pixel k (pixel p) passed the photometric check on:
// its family's plane through its point (fronto-parallel: the plane at its depth), or its slanted
// window's plane there.
Eigen::Matrix3d CheckedWindowHomography(const PlaneSweep& sweep, std::size_t k, const Eigen::Vector2i& p, const Pose& left,
                                        const Pose& right, const PinholeCamera& camera) {
  const Eigen::Vector3d normal = sweep.normal[k].isZero() ? sweep.plane_normal : sweep.normal[k].cast<double>();
  const Eigen::Vector3d point = double(sweep.depth[k]) * camera.PixelToRay(p.x(), p.y());
  return PlaneHomography(left, right, camera, normal, normal.dot(point));
}

// The true depth along the optical axis of the ground z = 0 at pixel p of a camera `height` up.
double GroundDepth(const Pose& pose, const PinholeCamera& camera, const Eigen::Vector2i& p, double height) {
  return height / -(pose.rotation * camera.PixelToRay(p.x(), p.y())).z();
}

SweepCurve CurveOf(const std::vector<float>& scores, double min_zncc = 0.9) {
  SweepCurve curve;
  for (const float s : scores) curve.Add(s, !std::isnan(s), min_zncc);
  return curve;
}

// By hand: one peak at plane 2 (0.8, 0.95, 0.9): the parabola's vertex lies at
// 2 + 0.5 (0.8 - 0.9) / (0.8 - 1.9 + 0.9) = 2 + 0.25.
TEST(SweepCurveTest, HandBuiltCurves) {
  double index = -1;
  EXPECT_EQ(CurveOf({0.1f, 0.8f, 0.95f, 0.9f, 0.2f}).Classify(5, 0.9, &index), SweepStatus::kMatched);
  EXPECT_NEAR(index, 2.25, 1e-6);
  // Two places on the sweep pass the check: the match could as well be either.
  EXPECT_EQ(CurveOf({0.1f, 0.95f, 0.3f, 0.92f, 0.2f}).Classify(5, 0.9, &index), SweepStatus::kAmbiguous);
  // A plane where the window leaves the image (NaN) splits a run as well.
  EXPECT_EQ(CurveOf({0.1f, 0.95f, NAN, 0.92f, 0.2f}).Classify(5, 0.9, &index), SweepStatus::kAmbiguous);
  // Nothing reaches the check; or the best is at the nearest or farthest plane.
  EXPECT_EQ(CurveOf({0.1f, 0.5f, 0.8f, 0.3f}).Classify(4, 0.9, &index), SweepStatus::kNoMatch);
  EXPECT_EQ(CurveOf({0.97f, 0.91f, 0.3f, 0.2f}).Classify(4, 0.9, &index), SweepStatus::kAtRangeEnd);
  EXPECT_EQ(CurveOf({0.2f, 0.3f, 0.91f, 0.97f}).Classify(4, 0.9, &index), SweepStatus::kAtRangeEnd);
  // Flat windows everywhere (NaN) inside the image: no match; never inside: out of image.
  EXPECT_EQ(CurveOf({NAN, NAN, NAN}).Classify(3, 0.9, &index), SweepStatus::kOutOfImage);
  SweepCurve flat;
  for (int i = 0; i < 3; ++i) flat.Add(NAN, true, 0.9);
  EXPECT_EQ(flat.Classify(3, 0.9, &index), SweepStatus::kNoMatch);
  // A flat top keeps the first best plane and no sub-plane offset beyond half a plane.
  EXPECT_EQ(CurveOf({0.1f, 0.95f, 0.95f, 0.2f}).Classify(4, 0.9, &index), SweepStatus::kMatched);
  EXPECT_GE(index, 0.5);
  EXPECT_LE(index, 1.5);
  // The best plane whatever the status (what the left-right check reads where a sweep refused a
  // pixel): the matched curve's sub-plane index; by hand for the unmatched one, the parabola through
  // 0.5, 0.8, 0.3 has its vertex 0.5 (0.5 - 0.3) / (0.5 - 1.6 + 0.3) = -0.125 planes off plane 2.
  EXPECT_NEAR(CurveOf({0.1f, 0.8f, 0.95f, 0.9f, 0.2f}).BestIndex(), 2.25, 1e-6);
  EXPECT_NEAR(CurveOf({0.1f, 0.5f, 0.8f, 0.3f}).BestIndex(), 1.875, 1e-6);
  EXPECT_EQ(CurveOf({0.97f, 0.91f, 0.3f, 0.2f}).BestIndex(), 0.0);  // at an end: no neighbour, no offset
  EXPECT_TRUE(std::isnan(CurveOf({NAN, NAN, NAN}).BestIndex()));
}

struct SweepScene {
  EmbreeDevice device;
  MeshScene scene{device, GroundPlane()};
  PinholeCamera camera;
  // From 3 m above the ground down to 2.2 m, a little to the side: the epipole is in the image.
  Pose left = LookingDown(0.0, 0.0, 3.0);
  Pose right = LookingDown(0.12, 0.06, 2.2);
};

TEST(SweepPlanesTest, EndsAreTheRangeAndNoSampledPointMovesMoreThanAStep) {
  SweepScene s;
  s.right.rotation = s.right.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  PlaneSweepOptions options;
  options.max_planes = 4096;  // not capped
  const auto [rho, step] = SweepPlanes(s.left, s.right, s.camera, 1.0, 6.0, options);
  ASSERT_GE(rho.size(), 3u);
  EXPECT_DOUBLE_EQ(rho.front(), 1 / 6.0);
  EXPECT_DOUBLE_EQ(rho.back(), 1 / 1.0);
  EXPECT_TRUE(std::is_sorted(rho.begin(), rho.end()));
  EXPECT_LE(step, options.max_plane_step + 1e-12);
  // At the sample pixels (16 x 12), consecutive planes move no projection more than ~a step (the
  // spacing is exact per bin of 1/2048 of the range; a plane inside a bin may add one bin's share).
  double largest = 0;
  for (int sy = 0; sy < 12; ++sy)
    for (int sx = 0; sx < 16; ++sx) {
      const Eigen::Vector3d ray = s.camera.PixelToRay((sx + 0.5) * s.camera.width / 16, (sy + 0.5) * s.camera.height / 12);
      for (std::size_t i = 0; i + 1 < rho.size(); ++i) {
        const Eigen::Vector3d a = s.right.WorldToCamera(s.left.CameraToWorld(ray / rho[i]));
        const Eigen::Vector3d b = s.right.WorldToCamera(s.left.CameraToWorld(ray / rho[i + 1]));
        if (a.z() <= 0 || b.z() <= 0) continue;
        const Eigen::Vector2d qa = s.camera.Project(a), qb = s.camera.Project(b);
        const auto inside = [&](const Eigen::Vector2d& q) {
          return q.x() >= 0 && q.y() >= 0 && q.x() <= s.camera.width - 1 && q.y() <= s.camera.height - 1;
        };
        if (!inside(qa) || !inside(qb)) continue;
        largest = std::max(largest, (qa - qb).norm());
      }
    }
  EXPECT_LE(largest, 1.1 * step);
  EXPECT_GT(largest, 0.5 * step);  // and the spacing is not wastefully fine
  // Capped: fewer planes, spaced wider, and said so.
  options.max_planes = 8;
  const auto [few, wide] = SweepPlanes(s.left, s.right, s.camera, 1.0, 6.0, options);
  EXPECT_EQ(few.size(), 8u);
  EXPECT_GT(wide, 1.0);
  EXPECT_THROW(SweepPlanes(s.left, s.right, s.camera, 2.0, 1.0, {}), std::invalid_argument);
  PlaneSweepOptions bad;
  bad.max_plane_step = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = {};
  bad.max_planes = 2;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

// The fast path (OpenCV's warp and integral images, the window's inside test per row) against the
// oracle: every plane of a pixel's curve scored by WarpedWindowZncc, read by the same SweepCurve.
// OpenCV's bilinear warp rounds sample positions to 1/32 pixel, so scores agree to a stated bound,
// not bit for bit; the best plane agrees unless two planes are that close. For the fronto-parallel
// family and for one of a world normal (tilted 30 degrees off the vertical, so that its planes are
// not fronto-parallel to the downward-looking left camera).
TEST(PlaneSweepTest, FastScoresAreTheOracleCurve) {
  SweepScene s;
  s.right.rotation = s.right.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
  const GrayImage a = ToGray(Render(s.scene, s.left, s.camera)), b = ToGray(Render(s.scene, s.right, s.camera));
  SweepRules rules;
  rules.occlusion_edge_radius = 0;
  PlaneSweepOptions every_plane;  // no coarse pass: every pixel sweeps every plane
  every_plane.min_planes_for_coarse_pass = kMaxPlanes;
  every_plane.max_planes = kMaxPlanes;
  every_plane.left_right_max_diff = 0;  // one direction: the work counted below
  const Eigen::Vector3d tilted(std::sin(M_PI / 6), 0, -std::cos(M_PI / 6));
  for (const std::optional<Eigen::Vector3d>& family : {std::optional<Eigen::Vector3d>(), std::optional(tilted)}) {
    SCOPED_TRACE(family ? "tilted family" : "fronto-parallel family");
    const PlaneSweep sweep = SweepFamily(a, b, s.left, s.right, s.camera, 1.5, 5.0, 2, rules, every_plane, family);
    const Eigen::Vector3d normal = family ? Eigen::Vector3d(s.left.rotation.conjugate() * *family) : Eigen::Vector3d::UnitZ();
    ASSERT_LT((sweep.plane_normal - normal).norm(), 1e-12);
    ASSERT_EQ(sweep.planes_swept, sweep.inverse_distances.size() * std::size_t(sweep.columns * sweep.rows));
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> column(0, sweep.columns - 1), row(0, sweep.rows - 1);
    int compared = 0, matched = 0, same_plane = 0;
    double worst = 0;
    for (int trial = 0; trial < 600; ++trial) {
      const int i = column(rng), j = row(rng);
      const Eigen::Vector2i p(1 + 2 * i, 1 + 2 * j);
      const std::size_t k = std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i);
      const double facing = normal.dot(s.camera.PixelToRay(p.x(), p.y()));
      ASSERT_GE(facing, kMinFacing);  // every pixel of this view faces both families
      SweepCurve oracle;
      for (const double rho : sweep.inverse_distances) {
        const Eigen::Matrix3d h = PlaneHomography(s.left, s.right, s.camera, normal, 1 / rho);
        const bool inside = WindowInside(h, p, rules.radius, s.camera);
        oracle.Add(inside ? float(WarpedWindowZncc(a, p, b, h, rules.radius)) : NAN, inside, rules.min_zncc);
      }
      double oracle_index = 0;
      const SweepStatus want =
          oracle.Classify(int(sweep.inverse_distances.size()), rules.min_zncc - rules.candidate_margin, &oracle_index);
      if (want == SweepStatus::kOutOfImage) continue;
      ++compared;
      if (!std::isnan(sweep.plane_score[k]) && !std::isnan(oracle.best()))
        worst = std::max(worst, double(std::abs(sweep.plane_score[k] - oracle.best())));
      if (want != SweepStatus::kMatched || sweep.status[k] != SweepStatus::kMatched) continue;
      ++matched;
      // The plane's point on the pixel's ray: depth 1 / (rho n^T ray) along the optical axis.
      const double oracle_depth = 1 / (sweep.inverse_distances[std::size_t(std::floor(oracle_index))] * facing);
      same_plane += std::abs(sweep.depth[k] - oracle_depth) / oracle_depth < 0.02;
      // The check at the sub-plane depth is the oracle's score there, on the window's plane.
      EXPECT_NEAR(sweep.score[k], WarpedWindowZncc(a, p, b, CheckedWindowHomography(sweep, k, p, s.left, s.right, s.camera), rules.radius), 1e-6);
    }
    EXPECT_GT(compared, 200);
    EXPECT_GT(matched, 100);
    EXPECT_LT(worst, 2e-3) << "largest score difference";
    EXPECT_GE(same_plane, matched * 99 / 100);
  }
}

// The coarse pass's tiles (each sweeping the planes its coarse matches span) against the sweep of
// every plane everywhere: the same depths where both match, nearly as many matches, less work.
TEST(PlaneSweepTest, TilesFromTheCoarsePassAgreeWithTheFullSweep) {
  SweepScene s;
  s.right.rotation = s.right.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()));
  const GrayImage a = ToGray(Render(s.scene, s.left, s.camera)), b = ToGray(Render(s.scene, s.right, s.camera));
  PlaneSweepOptions full, tiled;
  full.min_planes_for_coarse_pass = full.max_planes = kMaxPlanes;
  const PlaneSweep everywhere = SweepFamily(a, b, s.left, s.right, s.camera, 0.5, 8.0, 2, {}, full, std::nullopt);
  const PlaneSweep coarse_to_fine = SweepFamily(a, b, s.left, s.right, s.camera, 0.5, 8.0, 2, {}, tiled, std::nullopt);
  ASSERT_EQ(everywhere.inverse_distances, coarse_to_fine.inverse_distances);
  ASSERT_TRUE(coarse_to_fine.coarse_reason.empty()) << coarse_to_fine.coarse_reason;
  std::size_t both = 0, agree = 0, only_full = 0, only_tiled = 0;
  for (std::size_t k = 0; k < everywhere.status.size(); ++k) {
    const bool f = everywhere.status[k] == SweepStatus::kMatched, t = coarse_to_fine.status[k] == SweepStatus::kMatched;
    only_full += f && !t;
    only_tiled += t && !f;
    if (!(f && t)) continue;
    ++both;
    agree += std::abs(everywhere.depth[k] - coarse_to_fine.depth[k]) < 1e-4f * everywhere.depth[k];
  }
  RecordProperty("matched_both", std::to_string(both));
  RecordProperty("only_full", std::to_string(only_full));
  RecordProperty("only_tiled", std::to_string(only_tiled));
  EXPECT_GT(both, 20000u);
  EXPECT_EQ(agree, both);
  EXPECT_LT(only_full, both / 10);
  EXPECT_LT(coarse_to_fine.planes_swept * 3, everywhere.planes_swept);
}

// Motion along the view, which the rectified path cannot serve (an epipole in the image): the plane
// sweep reconstructs the ground, accurately, with no confident gross errors; DIS is recorded.
TEST(PlaneSweepTest, ForwardMotionReconstructsTheGround) {
  SweepScene s;
  std::string why;
  ASSERT_FALSE(RectifyPair(s.left, s.right, s.camera, &why));
  for (const double turn : {0.0, 0.25}) {
    Pose right = s.right;
    right.rotation = right.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitY()));
    const GrayImage a = ToGray(Render(s.scene, s.left, s.camera)), b = ToGray(Render(s.scene, right, s.camera));
    ReconstructionOptions options;
    options.matcher = ReconstructionOptions::Matcher::kSweep;
    const ReconstructionResult r = ReconstructPair(a, b, s.left, right, s.camera, options);
    EXPECT_EQ(r.report.matcher, "sweep");
    EXPECT_GT(r.report.sweep_planes, 10);
    ASSERT_GT(r.points.size(), 5000u) << r.report.ToString();
    std::vector<double> relative;
    int confident_gross = 0;
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      const double error = r.points[i].z();  // the ground is z = 0
      relative.push_back(std::abs(error) / (s.left.position - r.points[i]).norm());
      confident_gross += std::abs(error) > 0.05 && error * error > 16 * r.covariances[i](2, 2);
    }
    std::nth_element(relative.begin(), relative.begin() + long(relative.size() / 2), relative.end());
    EXPECT_LT(relative[relative.size() / 2], 0.02) << "turn " << turn;
    EXPECT_LT(confident_gross, int(0.002 * double(r.points.size())) + 1) << "turn " << turn << ": " << r.report.ToString();
    options.matcher = ReconstructionOptions::Matcher::kDis;
    RecordProperty(turn == 0 ? "dis_points_straight" : "dis_points_turned",
                   std::to_string(ReconstructPair(a, b, s.left, right, s.camera, options).points.size()));
    RecordProperty(turn == 0 ? "sweep_points_straight" : "sweep_points_turned", std::to_string(r.points.size()));
  }
}

// By hand, on a 12 x 9 grid of plane indices (NaN: no depth), the pixel (3, 4) walking right (and
// diagonally, the same):
//  - a ramp rising 0.5 planes per cell with a hole at columns 5-6: across it column 7 holds
//    3 + 4 x 0.5 = 5 as extrapolated: a hole, not an occlusion;
//  - column 7 at 6.5 (1.5 planes off the extrapolation): an occlusion; at 5.9: within one plane;
//  - the hole reaching the grid's edge, or wider than max_cells: the far side unknown, an occlusion;
//  - the hole 3 cells away with radius 2: not near the pixel.
TEST(GapIsOcclusionTest, HandBuiltGrids) {
  const int columns = 12, rows = 9;
  const auto ramp = [&](std::initializer_list<int> holes) {
    std::vector<double> g(std::size_t(columns * rows));
    for (int j = 0; j < rows; ++j)
      for (int i = 0; i < columns; ++i) g[std::size_t(j * columns + i)] = 0.5 * i + 1.5;
    for (const int i : holes)
      for (int j = 0; j < rows; ++j) g[std::size_t(j * columns + i)] = NAN;
    return g;
  };
  std::vector<double> g = ramp({5, 6});
  EXPECT_FALSE(GapIsOcclusion(g, columns, rows, 3, 4, 2, 32));
  for (int j = 0; j < rows; ++j) g[std::size_t(j * columns + 7)] = 6.5;
  EXPECT_TRUE(GapIsOcclusion(g, columns, rows, 3, 4, 2, 32));
  for (int j = 0; j < rows; ++j) g[std::size_t(j * columns + 7)] = 5.9;
  EXPECT_FALSE(GapIsOcclusion(g, columns, rows, 3, 4, 2, 32));
  EXPECT_TRUE(GapIsOcclusion(ramp({5, 6, 7, 8, 9, 10, 11}), columns, rows, 3, 4, 2, 32));
  EXPECT_TRUE(GapIsOcclusion(ramp({5, 6, 7, 8}), columns, rows, 3, 4, 2, 3));
  EXPECT_FALSE(GapIsOcclusion(ramp({6, 7}), columns, rows, 3, 4, 2, 32));
  EXPECT_TRUE(GapIsOcclusion(ramp({6, 7, 8, 9, 10, 11}), columns, rows, 3, 4, 3, 32));
  EXPECT_THROW(GapIsOcclusion(ramp({3}), columns, rows, 3, 4, 2, 32), std::invalid_argument);
  EXPECT_THROW(GapIsOcclusion(g, columns, rows + 1, 3, 4, 2, 32), std::invalid_argument);
}

// The ground seen obliquely: cameras 1 m up looking 34 degrees down, 1 m apart, their views 26
// degrees apart in yaw (SlantedWindowsMatchObliqueGround, TheGroundsFamily...).
struct ObliqueGroundPair {
  EmbreeDevice device;
  MeshScene scene{device, GroundPlane()};
  PinholeCamera camera;
  Pose left = Pose::FromPositionYawPitch({0, 0, 1.0}, 0.35, -0.6);
  Pose right = Pose::FromPositionYawPitch({0.55, -0.85, 1.0}, 0.8, -0.6);
  GrayImage a = ToGray(Render(scene, left, camera)), b = ToGray(Render(scene, right, camera));
};

// The ground seen obliquely (cameras 1 m up looking 34 degrees down, 1 m apart, their views 26
// degrees apart in yaw): the ground is foreshortened and turned differently in the two views; at
// its true depth 18 % of the pixels' windows reach 0.9 fronto-parallel, 92 % on the ground's plane.
// Slanted windows match more pixels, as accurately, on roughly the ground's normal; their score is
// the oracle's on that plane; without them (slant_radius 0) every window is fronto-parallel. The
// occlusion rules and the left-right check are off: on this pair they leave under 200 matches
// either way (the matches are patchy, and the rule around regions without depths takes most).
TEST(PlaneSweepTest, SlantedWindowsMatchObliqueGround) {
  const ObliqueGroundPair pair;
  const PinholeCamera& camera = pair.camera;
  const Pose &left = pair.left, &right = pair.right;
  const GrayImage &a = pair.a, &b = pair.b;
  SweepRules rules;
  rules.occlusion_edge_radius = 0;
  rules.invalid_edge_radius = 0;
  PlaneSweepOptions slanted, fronto;
  slanted.left_right_max_diff = fronto.left_right_max_diff = 0;
  fronto.slant_radius = 0;
  const PlaneSweep with = SweepFamily(a, b, left, right, camera, 0.5, 8.0, 2, rules, slanted, std::nullopt);
  const PlaneSweep without = SweepFamily(a, b, left, right, camera, 0.5, 8.0, 2, rules, fronto, std::nullopt);
  const Eigen::Vector3d ground_normal = left.rotation.conjugate() * Eigen::Vector3d(0, 0, -1);  // away from the camera
  const auto relative_error = [&](const PlaneSweep& sweep, int i, int j) {
    const Eigen::Vector2i p = sweep.Pixel(i, j);
    const double true_depth = 1.0 / -(left.rotation * camera.PixelToRay(p.x(), p.y())).z();  // the ground from 1 m up
    return std::abs(sweep.depth[std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i)] - true_depth) / true_depth;
  };
  int matched_with = 0, matched_without = 0, gross_with = 0, gross_without = 0, slanted_windows = 0;
  std::vector<double> relative, angles;
  for (int j = 0; j < with.rows; ++j)
    for (int i = 0; i < with.columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(with.columns) + std::size_t(i);
      EXPECT_TRUE(without.normal[k].isZero());
      if (without.status[k] == SweepStatus::kMatched) {
        ++matched_without;
        gross_without += relative_error(without, i, j) > 0.05;
      }
      if (with.status[k] != SweepStatus::kMatched) continue;
      ++matched_with;
      relative.push_back(relative_error(with, i, j));
      gross_with += relative.back() > 0.05;
      if (with.normal[k].isZero()) continue;
      const Eigen::Vector2i p = with.Pixel(i, j);
      if (slanted_windows++ % 50 == 0) {
        EXPECT_NEAR(with.score[k], WarpedWindowZncc(a, p, b, CheckedWindowHomography(with, k, p, left, right, camera), rules.radius), 1e-6);
      }
      angles.push_back(std::acos(std::clamp(with.normal[k].cast<double>().dot(ground_normal), -1.0, 1.0)) * 180 / M_PI);
    }
  RecordProperty("matched_fronto_parallel", matched_without);
  RecordProperty("matched_slanted", matched_with);
  ASSERT_GT(matched_with, matched_without * 5 / 4) << "fronto-parallel only: " << matched_without;
  ASSERT_GT(slanted_windows, matched_with / 5);
  EXPECT_LE(double(gross_with) / matched_with, double(gross_without) / matched_without + 0.005);
  std::nth_element(relative.begin(), relative.begin() + long(relative.size() / 2), relative.end());
  EXPECT_LT(relative[relative.size() / 2], 0.02);
  std::nth_element(angles.begin(), angles.begin() + long(angles.size() / 2), angles.end());
  EXPECT_LT(angles[angles.size() / 2], 20.0) << "median angle of the slanted windows' normals to the ground's";
  fronto.slant_radius = -1;
  EXPECT_THROW(fronto.Check(), std::invalid_argument);
}

// Multiple sweeping directions on the oblique ground of the test above (the slanted windows off, to
// see the family alone): the fronto-parallel family matches few pixels there; with the ground's own
// family ((0, 0, -1) in the world) the sweep matches many more, as accurately, and each of the
// family's matches passed the check on the ground's plane through its point (the oracle's score).
TEST(PlaneSweepTest, TheGroundsFamilyMatchesWhereFrontoParallelWindowsDoNot) {
  const ObliqueGroundPair pair;
  const PinholeCamera& camera = pair.camera;
  const Pose &left = pair.left, &right = pair.right;
  const GrayImage &a = pair.a, &b = pair.b;
  PlaneSweepOptions fronto, ground;
  fronto.slant_radius = ground.slant_radius = 0;
  fronto.world_normals = {};
  fronto.estimated_families = ground.estimated_families = 0;
  fronto.feature_families = ground.feature_families = 0;
  ground.world_normals = {Eigen::Vector3d(0, 0, -1)};
  const PlaneSweep alone = SweepPair(a, b, left, right, camera, 0.5, 8.0, 2, {}, fronto);
  const PlaneSweep merged = SweepPair(a, b, left, right, camera, 0.5, 8.0, 2, {}, ground);
  const Eigen::Vector3f ground_normal = (left.rotation.conjugate() * Eigen::Vector3d(0, 0, -1)).cast<float>();
  const auto count = [&](const PlaneSweep& sweep, std::vector<double>* relative, int* from_family) {
    return ForEachMatch(sweep, [&](std::size_t k, const Eigen::Vector2i& p) {
      const double true_depth = GroundDepth(left, camera, p, 1.0);
      relative->push_back(std::abs(sweep.depth[k] - true_depth) / true_depth);
      if (sweep.normal[k].isZero()) return;
      EXPECT_LT((sweep.normal[k] - ground_normal).norm(), 1e-6f);  // no slanted windows: the family's
      if ((*from_family)++ % 50 == 0) {
        const Eigen::Vector3d point = double(sweep.depth[k]) * camera.PixelToRay(p.x(), p.y());
        const Eigen::Matrix3d h = PlaneHomography(left, right, camera, ground_normal.cast<double>(),
                                                  ground_normal.cast<double>().dot(point));
        EXPECT_NEAR(sweep.score[k], WarpedWindowZncc(a, p, b, h, 7), 1e-6);
      }
    });
  };
  std::vector<double> relative_alone, relative_merged;
  int family_alone = 0, family_merged = 0;
  const int matched_alone = count(alone, &relative_alone, &family_alone);
  const int matched_merged = count(merged, &relative_merged, &family_merged);
  RecordProperty("matched_fronto_parallel", matched_alone);
  RecordProperty("matched_with_the_grounds_family", matched_merged);
  EXPECT_EQ(family_alone, 0);
  ASSERT_GT(matched_merged, 2 * matched_alone + 1000) << "fronto-parallel alone: " << matched_alone;
  ASSERT_GT(family_merged, matched_merged / 2);
  const auto gross_share = [](const std::vector<double>& relative) {
    return double(std::count_if(relative.begin(), relative.end(), [](double e) { return e > 0.05; })) / double(relative.size());
  };
  EXPECT_LE(gross_share(relative_merged), gross_share(relative_alone) + 0.005);
  std::nth_element(relative_merged.begin(), relative_merged.begin() + long(relative_merged.size() / 2), relative_merged.end());
  EXPECT_LT(relative_merged[relative_merged.size() / 2], 0.01);
}

// SweepPair's merge by hand, on a grid of 7 pixels in a row (the left camera's, 2 px apart), the
// fronto-parallel sweep `merged` and a family's `other` (depth 2 m; 1 px at 2 m is ~0.5 % of depth
// for this 0.3 m baseline):
//  0: only merged matched: kept;     1: only other matched: taken, with other's plane normal;
//  2: both, agreeing (0.01 % apart), other's score higher: other's depth and score;
//  3: both, agreeing, merged's score higher (or equal): merged's;
//  4: both, 20 % apart: kFamiliesDisagree, and stays so when a later family matches it alone;
//  5: merged matched, other found it ambiguous: kAmbiguous (a repetitive texture);
//  6: merged found it ambiguous, other matched: stays kAmbiguous.
TEST(MergeFamilyTest, HandBuiltGrid) {
  const PinholeCamera camera;
  const Pose left = Pose::FromPositionYawPitch({0, 0, 1}, 0, 0);
  Pose right = left;
  right.position += left.rotation * Eigen::Vector3d(0.3, 0, 0);
  const auto grid = [](std::initializer_list<SweepStatus> status, std::initializer_list<float> depth,
                       std::initializer_list<float> score) {
    PlaneSweep g;
    g.stride = 2;
    g.columns = 7;
    g.rows = 1;
    g.status = status;
    g.depth = depth;
    g.score = score;
    g.plane_score = score;
    g.normal.assign(7, Eigen::Vector3f::Zero());
    return g;
  };
  const SweepStatus m = SweepStatus::kMatched, no = SweepStatus::kNoMatch, amb = SweepStatus::kAmbiguous;
  PlaneSweep merged = grid({m, no, m, m, m, m, amb}, {2.0f, NAN, 2.0f, 2.0f, 2.0f, 2.0f, NAN},
                           {0.95f, NAN, 0.91f, 0.96f, 0.95f, 0.95f, NAN});
  PlaneSweep other = grid({no, m, m, m, m, amb, m}, {NAN, 2.0f, 2.0002f, 2.0002f, 2.4f, NAN, 2.0f},
                          {NAN, 0.93f, 0.97f, 0.96f, 0.99f, NAN, 0.99f});
  other.plane_normal = Eigen::Vector3d(0, 0.6, 0.8);
  MergeFamily(other, left, right, camera, 1.0, &merged);
  const std::vector<SweepStatus> want = {m, m, m, m, SweepStatus::kFamiliesDisagree, amb, amb};
  EXPECT_EQ(merged.status, want);
  EXPECT_EQ(merged.depth[0], 2.0f);
  EXPECT_EQ(merged.depth[1], 2.0f);
  EXPECT_EQ(merged.normal[1], Eigen::Vector3f(0, 0.6f, 0.8f));
  EXPECT_EQ(merged.depth[2], 2.0002f);
  EXPECT_EQ(merged.score[2], 0.97f);
  EXPECT_EQ(merged.depth[3], 2.0f);
  EXPECT_TRUE(merged.normal[3].isZero());
  for (const int k : {4, 5, 6}) EXPECT_TRUE(std::isnan(merged.depth[std::size_t(k)])) << k;
  const PlaneSweep later = grid({no, no, no, no, m, m, m}, {NAN, NAN, NAN, NAN, 2.0f, 2.0f, 2.0f},
                                {NAN, NAN, NAN, NAN, 0.99f, 0.99f, 0.99f});
  MergeFamily(later, left, right, camera, 1.0, &merged);
  EXPECT_EQ(merged.status, want);
  PlaneSweep smaller = later;
  smaller.columns = 6;
  EXPECT_THROW(MergeFamily(smaller, left, right, camera, 1.0, &merged), std::invalid_argument);
}

// DominantNormals on a hand-built sweep: the left camera 1.2 m up looking along world +x; the grid's
// left third sees a wall turned 50 degrees (normal (cos 50, sin 50, 0) in the world), its middle a
// wall facing the camera (fronto-parallel: never a family), its lower right the floor. Found: the
// two surfaces that are not fronto-parallel, each within 3 degrees, the better supported first; an
// excluded normal is not found again; with min_support above a surface's pixels, only the other.
TEST(DominantNormalsTest, FindsTheObliqueSurfaces) {
  const PinholeCamera camera;
  const Pose left = Pose::FromPositionYawPitch({0, 0, 1.2}, 0, 0);
  PlaneSweep sweep;
  sweep.stride = 4;
  sweep.columns = (camera.width - 2 + 3) / 4;
  sweep.rows = (camera.height - 2 + 3) / 4;
  const std::size_t n = std::size_t(sweep.columns) * std::size_t(sweep.rows);
  sweep.status.assign(n, SweepStatus::kNoMatch);
  sweep.depth.assign(n, NAN);
  const Eigen::Vector3d wall(std::cos(50 * M_PI / 180), std::sin(50 * M_PI / 180), 0), floor(0, 0, -1);
  // A world plane n^T (X - c) = d seen from camera centre c: the depth along the optical axis of
  // pixel p is d / (n_cam^T ray), n_cam = R^T n.
  const auto depth_on = [&](const Eigen::Vector3d& world_normal, double d, const Eigen::Vector2i& p) {
    return float(d / (left.rotation.conjugate() * world_normal).dot(camera.PixelToRay(p.x(), p.y())));
  };
  int on_wall = 0, on_floor = 0;
  for (int j = 0; j < sweep.rows; ++j)
    for (int i = 0; i < sweep.columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i);
      const Eigen::Vector2i p = sweep.Pixel(i, j);
      sweep.status[k] = SweepStatus::kMatched;
      if (i < sweep.columns / 3) {
        sweep.depth[k] = depth_on(wall, 2.0, p);
        ++on_wall;
      } else if (j > sweep.rows * 2 / 3 && i > sweep.columns * 2 / 3) {
        sweep.depth[k] = depth_on(floor, 1.2, p);
        ++on_floor;
      } else {
        sweep.depth[k] = 3.0f;  // a wall facing the camera
      }
    }
  ASSERT_GT(on_wall, on_floor);
  const auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI;
  };
  const std::vector<Eigen::Vector3d> found = DominantNormals(sweep, left, camera, {}, 3, 50);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_LT(angle(found[0], wall), 3.0);
  EXPECT_LT(angle(found[1], floor), 3.0);
  const std::vector<Eigen::Vector3d> without_floor = DominantNormals(sweep, left, camera, {floor}, 3, 50);
  ASSERT_EQ(without_floor.size(), 1u);
  EXPECT_LT(angle(without_floor[0], wall), 3.0);
  // The fitted normals are subsampled to 4000, evenly: the floor's share of them.
  const int floor_fitted = int(double(on_floor) * 4000 / double(n)) - 50;
  const std::vector<Eigen::Vector3d> wall_only = DominantNormals(sweep, left, camera, {}, 3, floor_fitted + 200);
  ASSERT_EQ(wall_only.size(), 1u);
  EXPECT_LT(angle(wall_only[0], wall), 3.0);
}

// IsNewFamily by hand: the floor's family (normal (0, 0, -1)) from a camera looking straight down
// is the fronto-parallel family (skipped); from one looking ahead, 30 degrees down or 10 degrees up,
// some pixels face the floor (the lowest row's rays, 23.4 degrees below the axis, meet it at most
// 80 degrees off its normal); from one looking 60 degrees up or straight up, none does.
TEST(IsNewFamilyTest, HandBuiltPoses) {
  const PinholeCamera camera;
  const Eigen::Vector3d floor(0, 0, -1);
  EXPECT_FALSE(IsNewFamily(floor, LookingDown(0, 0, 2), camera));
  EXPECT_TRUE(IsNewFamily(floor, Pose::FromPositionYawPitch({0, 0, 1}, 0, 0), camera));
  EXPECT_TRUE(IsNewFamily(floor, Pose::FromPositionYawPitch({0, 0, 1}, 0, -M_PI / 6), camera));
  EXPECT_TRUE(IsNewFamily(floor, Pose::FromPositionYawPitch({0, 0, 1}, 0, M_PI / 18), camera));
  EXPECT_FALSE(IsNewFamily(floor, Pose::FromPositionYawPitch({0, 0, 1}, 0, M_PI / 3), camera));
  EXPECT_FALSE(IsNewFamily(floor, Pose::FromPositionYawPitch({0, 0, 1}, 0, M_PI / 2), camera));
}

// Holes that are not occlusions: the forward-motion pair over the ground with 12 squares of 40 x 40
// px of the left image made flat (no window there matches). Refusing every match within 4 px of a
// region without depths (the rule before occlusion_across_gaps) refuses a ring around each hole;
// across gaps the far side continues the ground and the ring stays, with no gross error more.
TEST(PlaneSweepTest, HolesOnOneSurfaceAreNotOcclusions) {
  SweepScene s;
  GrayImage a = ToGray(Render(s.scene, s.left, s.camera));
  const GrayImage b = ToGray(Render(s.scene, s.right, s.camera));
  for (int square = 0; square < 12; ++square) {
    const int x0 = 60 + 130 * (square % 4), y0 = 70 + 130 * (square / 4);
    for (int y = y0; y < y0 + 40; ++y)
      for (int x = x0; x < x0 + 40; ++x) a.pixels[std::size_t(y) * std::size_t(a.width) + std::size_t(x)] = 128;
  }
  PlaneSweepOptions across, everywhere;
  everywhere.occlusion_across_gaps = false;
  const auto count = [&](const PlaneSweep& sweep, int* gross) {
    return ForEachMatch(sweep, [&](std::size_t k, const Eigen::Vector2i& p) {
      const double true_depth = GroundDepth(s.left, s.camera, p, 3.0);  // the ground from 3 m up
      *gross += std::abs(sweep.depth[k] - true_depth) > 0.05 * true_depth;
    });
  };
  int gross_across = 0, gross_everywhere = 0;
  const int kept_across = count(SweepFamily(a, b, s.left, s.right, s.camera, 1.0, 8.0, 2, {}, across, std::nullopt), &gross_across);
  const int kept_everywhere =
      count(SweepFamily(a, b, s.left, s.right, s.camera, 1.0, 8.0, 2, {}, everywhere, std::nullopt), &gross_everywhere);
  RecordProperty("kept_across_gaps", kept_across);
  RecordProperty("kept_rule_everywhere", kept_everywhere);
  // A hole is 20 x 20 grid pixels; its ring within 2 cells (4 px), (20 + 4)^2 - 20^2 = 176 grid
  // pixels, a little more where the edge mask spreads one cell past it: measured 29.6 k against
  // 27.2 k (202 per hole). Asserted: at least half the rings.
  EXPECT_GT(kept_across, kept_everywhere + 12 * 88) << "rule everywhere: " << kept_everywhere;
  EXPECT_LE(gross_across, gross_everywhere + kept_across / 1000);
}

// The sweep's former sub-plane score, one sample at a time (the oracle of the vectorised rows of
// FastWarpedWindowZncc: compiled with the same flags, the same expression must give the same bits).
double OneSampleAtATimeZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                            int radius) {
  const int u0 = p.x() - radius, v0 = p.y() - radius, u1 = p.x() + radius, v1 = p.y() + radius;
  if (u0 < 0 || v0 < 0 || u1 >= left.width || v1 >= left.height) return NAN;
  for (const int u : {u0, u1})
    for (const int v : {v0, v1}) {
      const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
      if (!(x.z() > 0)) return NAN;
      const double qx = x.x() / x.z(), qy = x.y() / x.z();
      if (!(qx >= 0 && qy >= 0 && qx <= right.width - 1 && qy <= right.height - 1)) return NAN;
    }
  const Eigen::Vector3d step = h.col(0);
  const std::uint8_t* image = right.pixels.data();
  const int width = right.width;
  double sa = 0, saa = 0, sb = 0, sbb = 0, sab = 0;
  for (int v = v0; v <= v1; ++v) {
    Eigen::Vector3d x = h * Eigen::Vector3d(u0, v, 1.0);
    const std::uint8_t* row = left.pixels.data() + std::size_t(v) * std::size_t(left.width);
    for (int u = u0; u <= u1; ++u, x += step) {
      const double w = 1 / x.z(), qx = x.x() * w, qy = x.y() * w;
      const int ix = std::clamp(int(qx), 0, width - 2), iy = std::clamp(int(qy), 0, right.height - 2);
      const double fx = qx - ix, fy = qy - iy;
      const std::uint8_t* top = image + std::size_t(iy) * std::size_t(width) + std::size_t(ix);
      const std::uint8_t* bottom = top + width;
      const double a = row[u], b = (1 - fy) * ((1 - fx) * top[0] + fx * top[1]) + fy * ((1 - fx) * bottom[0] + fx * bottom[1]);
      sa += a;
      saa += a * a;
      sb += b;
      sbb += b * b;
      sab += a * b;
    }
  }
  const double n = double((2 * radius + 1) * (2 * radius + 1));
  const double var_a = saa - sa * sa / n, var_b = sbb - sb * sb / n;
  if (!(var_a > 1e-6 * n && var_b > 1e-6 * n)) return NAN;
  return (sab - sa * sb / n) / std::sqrt(var_a * var_b);
}

// The sub-plane check's fast score against the one-sample-at-a-time code bit for bit and against
// WarpedWindowZncc within rounding, on random textures and homographies (windows inside, across the
// right image's border, behind its camera: NaN), radii 1-9 (over 7: rows longer than the vector
// path's 16 samples).
TEST(FastWarpedWindowZnccTest, EqualsTheOneSampleLoopBitForBitAndTheOracleWithinRounding) {
  std::mt19937 rng(21);
  std::uniform_int_distribution<int> gray(0, 255);
  GrayImage left{160, 120, std::vector<std::uint8_t>(160 * 120)}, right = left;
  for (auto& v : left.pixels) v = std::uint8_t(gray(rng));
  for (auto& v : right.pixels) v = std::uint8_t(gray(rng));
  std::uniform_real_distribution<double> unit(-1, 1);
  std::uniform_int_distribution<int> column(0, 159), row(0, 119), radius(1, 9);
  int scored = 0, refused = 0;
  for (int c = 0; c < 4000; ++c) {
    const Eigen::Vector2i p(column(rng), row(rng));
    Eigen::Matrix3d h;
    h << 1 + 0.2 * unit(rng), 0.2 * unit(rng), 20 * unit(rng), 0.2 * unit(rng), 1 + 0.2 * unit(rng), 20 * unit(rng),
        2e-3 * unit(rng), 2e-3 * unit(rng), 1 + 0.1 * unit(rng);
    const int r = c < 3000 ? 7 : radius(rng);
    const double fast = FastWarpedWindowZncc(left, p, right, h, r), slow = OneSampleAtATimeZncc(left, p, right, h, r);
    if (std::isnan(slow)) {
      EXPECT_TRUE(std::isnan(fast));
      ++refused;
      continue;
    }
    ASSERT_EQ(std::memcmp(&fast, &slow, sizeof(double)), 0) << "case " << c << ", radius " << r << ": " << fast << " vs " << slow;
    EXPECT_NEAR(fast, WarpedWindowZncc(left, p, right, h, r), 1e-9);
    ++scored;
  }
  EXPECT_GT(scored, 1000);
  EXPECT_GT(refused, 1000);
}

TEST(PlaneSweepTest, BadInputThrows) {
  SweepScene s;
  const GrayImage a = ToGray(Render(s.scene, s.left, s.camera));
  const GrayImage small{4, 4, std::vector<std::uint8_t>(16, 0)};
  EXPECT_THROW(SweepPair(a, small, s.left, s.right, s.camera, 1, 5, 2, {}, {}), std::invalid_argument);
  EXPECT_THROW(SweepPair(a, a, s.left, s.right, s.camera, 0, 5, 2, {}, {}), std::invalid_argument);
  EXPECT_THROW(SweepPair(a, a, s.left, s.right, s.camera, 1, 5, 0, {}, {}), std::invalid_argument);
  EXPECT_EQ(ParseMatcher("sweep"), ReconstructionOptions::Matcher::kSweep);
  PlaneSweepOptions bad;
  bad.world_normals = {{0, 0, -2}};
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad.world_normals = {{NAN, 0, 1}};
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  const std::vector<void (*)(PlaneSweepOptions*)> families_out_of_range = {
      [](PlaneSweepOptions* o) { o->family_agreement = 0; },
      [](PlaneSweepOptions* o) { o->estimated_families = -1; },
      [](PlaneSweepOptions* o) { o->min_family_support = 0; },
      [](PlaneSweepOptions* o) { o->feature_families = -1; },
      [](PlaneSweepOptions* o) { o->min_feature_plane_points = 2; },
      [](PlaneSweepOptions* o) { o->feature_plane_tolerance = 0; },
  };
  for (const auto& spoil : families_out_of_range) {
    bad = {};
    spoil(&bad);
    EXPECT_THROW(bad.Check(), std::invalid_argument);
  }
  bad = {};
  bad.world_normals = {{0, 0, -2}};
  EXPECT_THROW(SweepPair(a, a, s.left, s.right, s.camera, 1, 5, 2, {}, bad), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
