#include "raycast/nbv_cost.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace scenic {
namespace {

TEST(NbvEquationsTest, PointRayCostEq2HandComputed) {
  const Eigen::Vector3d lambda_e(0, 0, 2);  // lambda = 2 along z
  // Perpendicular ray: |lambda e x r| = 2 -> exp(-2), the lowest cost.
  EXPECT_NEAR(PointRayCost(lambda_e, {1, 0, 0}), std::exp(-2.0), 1e-15);
  // Parallel ray: the cross product vanishes -> 1, the highest.
  EXPECT_NEAR(PointRayCost(lambda_e, {0, 0, 1}), 1.0, 1e-15);
  // 45 degrees: |lambda e x r| = 2 sin 45 = sqrt 2.
  EXPECT_NEAR(PointRayCost(lambda_e, Eigen::Vector3d(1, 0, 1).normalized()), std::exp(-std::sqrt(2.0)), 1e-15);
  // The sign of the eigenvector does not matter.
  EXPECT_NEAR(PointRayCost(-lambda_e, {1, 0, 0}), std::exp(-2.0), 1e-15);
}

TEST(NbvEquationsTest, VoxelRayCostEq3IsTheMeanOverPoints) {
  const std::vector<Eigen::Vector3d> points = {{0, 0, 2}, {0, 1, 0}};
  // Ray along x: |(0,0,2) x x| = 2, |(0,1,0) x x| = 1.
  EXPECT_NEAR(VoxelRayCost(points, {1, 0, 0}), (std::exp(-2.0) + std::exp(-1.0)) / 2, 1e-15);
  // Ray along y: first point 2, second 0.
  EXPECT_NEAR(VoxelRayCost(points, {0, 1, 0}), (std::exp(-2.0) + 1.0) / 2, 1e-15);
  EXPECT_EQ(VoxelRayCost({}, {1, 0, 0}), 1.0);
}

TEST(NbvEquationsTest, ViewCostEq4IsTheMeanOverRays) {
  const std::vector<double> costs = {0.7, 0.2, 0.3, 0.7};
  EXPECT_NEAR(ViewCost(costs), 0.475, 1e-15);
  EXPECT_THROW(ViewCost({}), std::invalid_argument);
}

TEST(NbvEquationsTest, RayGridThroughCellCentres) {
  const PinholeCamera camera;  // 640 x 480, cx 319.5, cy 239.5
  const auto grid = CameraRayGrid(camera, 2, 2);
  ASSERT_EQ(grid.size(), 4u);
  // u = 0.5 * 320 - 0.5 = 159.5 -> x = (159.5 - 319.5) / fx; v = 119.5 -> y = -120 / fy.
  EXPECT_NEAR(grid[0].x(), -160.0 / camera.fx, 1e-15);
  EXPECT_NEAR(grid[0].y(), -120.0 / camera.fy, 1e-15);
  EXPECT_NEAR(grid[3].x(), 160.0 / camera.fx, 1e-15);
  EXPECT_EQ(grid[3].z(), 1.0);
  NbvCostOptions zero;
  zero.rays_x = 0;
  EXPECT_THROW(zero.Check(), std::invalid_argument);
  NbvCostOptions bad_gamma;
  bad_gamma.gamma = 1.5;
  EXPECT_THROW(bad_gamma.Check(), std::invalid_argument);
}

// A random map: an empty room with random occupied blobs holding random points, and a block of
// the room left unobserved (so there are frontier voxels).
struct RandomMap {
  VoxelMap map;
  std::vector<Pose> poses;
  explicit RandomMap(std::uint64_t seed) : map(MakeOptions()) {
    std::mt19937_64 rng(seed);
    const double r = map.resolution();
    std::vector<Eigen::Vector3d> empty, occupied, unknown;
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 50; ++j)
        for (int k = 0; k < 30; ++k) {
          const Eigen::Vector3d c(r * i + r / 2, r * j + r / 2, r * k + r / 2);
          const bool wall = i == 0 || j == 0 || k == 0 || i == 59 || j == 49 || k == 29;
          (wall ? occupied : empty).push_back(c);
          if (i > 40 && j > 30 && k > 10 && !wall) unknown.push_back(c);
        }
    std::uniform_int_distribution<int> ci(3, 56), cj(3, 46), ck(3, 26);
    for (int b = 0; b < 25; ++b) {
      const int i0 = ci(rng), j0 = cj(rng), k0 = ck(rng);
      for (int i = i0 - 1; i <= i0 + 1; ++i)
        for (int j = j0 - 1; j <= j0 + 1; ++j)
          for (int k = k0; k <= k0 + 1; ++k) occupied.emplace_back(r * i + r / 2, r * j + r / 2, r * k + r / 2);
    }
    map.SetVoxelStates(empty, VoxelState::kEmpty);
    map.SetVoxelStates(unknown, VoxelState::kUnobserved);
    map.SetVoxelStates(occupied, VoxelState::kOccupied);
    // 1-4 points per occupied voxel with random anisotropic covariances.
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Matrix3d> covariances;
    std::uniform_real_distribution<double> u(-0.5, 0.5), sigma(0.005, 0.06);
    map.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& key) {
      const int n = 1 + int(rng() % 4);
      for (int p = 0; p < n; ++p) {
        points.push_back(map.CentreOf(key) + r * 0.9 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
        const Eigen::Matrix3d rotation =
            Eigen::Quaterniond(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
        const Eigen::Vector3d s(sigma(rng), sigma(rng), sigma(rng));
        covariances.push_back(rotation * s.cwiseAbs2().asDiagonal() * rotation.transpose());
      }
    });
    map.Integrate(points, covariances, {});
    std::uniform_real_distribution<double> px(0.3, 2.7), py(0.3, 2.2), pz(0.3, 1.2), angle(-M_PI, M_PI), pitch(-0.6, 0.6);
    while (poses.size() < 40) {
      const Eigen::Vector3d p(px(rng), py(rng), pz(rng));
      if (map.StateAt(p) != VoxelState::kEmpty) continue;
      poses.push_back(Pose::FromPositionYawPitch(p, angle(rng), pitch(rng)));
    }
  }
  static VoxelMapOptions MakeOptions() {
    VoxelMapOptions options;
    options.association_gate = 0;  // keep every point: no fusion
    return options;
  }
};

PinholeCamera SmallRangeCamera() {
  PinholeCamera camera;
  camera.far = 4.0;
  return camera;
}

TEST(NbvCostTest, EmbreeEqualsOctoMapReferenceExceptGrazingRays) {
  const EmbreeDevice device;
  std::size_t rays = 0, disagreements = 0, compared_poses = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RandomMap random(seed);
    const MapScene scene(device, random.map);
    ASSERT_GT(random.map.NumFrontier(), 0u);
    const NbvCostEvaluator fast(scene, SmallRangeCamera());
    const ReferenceNbvCost reference(random.map, SmallRangeCamera());
    const std::vector<double> costs = fast.Evaluate(random.poses);
    for (std::size_t p = 0; p < random.poses.size(); ++p) {
      const auto a = fast.CastView(random.poses[p]);
      const auto b = reference.CastView(random.poses[p]);
      ASSERT_EQ(a.size(), b.size());
      std::size_t pose_disagreements = 0;
      for (std::size_t i = 0; i < a.size(); ++i) {
        ++rays;
        const bool a_occupied = a[i].kind == HitKind::kOccupied, b_occupied = b[i].kind == HitKind::kOccupied;
        if (a_occupied != b_occupied || (a_occupied && a[i].key != b[i].key)) {
          ++pose_disagreements;
          continue;
        }
        EXPECT_NEAR(a[i].cost, b[i].cost, 1e-6) << "pose " << p << " ray " << i;
      }
      disagreements += pose_disagreements;
      if (pose_disagreements == 0) {
        ++compared_poses;
        EXPECT_NEAR(costs[p], reference.Evaluate(random.poses[p]), 1e-6) << "pose " << p;
      }
    }
  }
  const double fraction = double(disagreements) / double(rays);
  RecordProperty("grazing_ray_fraction", std::to_string(fraction));
  EXPECT_LT(fraction, 0.005) << disagreements << " of " << rays << " rays disagree";
  EXPECT_GT(compared_poses, 60u);
}

// Evaluate computes each hit's psi one ray late (software pipelining, nbv_cost.cpp); CastView
// computes it at once. Summed in ray order, both must give the same bits.
// The look-through rule (NbvCostOptions::look_through), hand-built: a closed 2 x 1 x 1 m room of
// known walls with points, and a sheet of unobserved space two voxels thick across the room at
// x in [0.5, 0.6) m. A camera at x = 0.31 m looking along +x meets the sheet at depth 0.19 m: by the
// paper's rule every ray that reaches it costs gamma; looking through it to 0.5 m, each of those
// rays meets the far wall (or a side wall beyond the sheet) instead, and costs psi < gamma here.
// A look-through depth before the sheet (0.15 m) changes nothing; the reference agrees ray by ray.
TEST(NbvCostTest, LookingThroughASheetOfUnobservedSpaceNextToTheCamera) {
  VoxelMap map(RandomMap::MakeOptions());
  const double r = map.resolution();
  std::vector<Eigen::Vector3d> empty, occupied, sheet, points;
  std::vector<Eigen::Matrix3d> covariances;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 20; ++j)
      for (int k = 0; k < 20; ++k) {
        const Eigen::Vector3d c(r * i + r / 2, r * j + r / 2, r * k + r / 2);
        const bool wall = i == 0 || j == 0 || k == 0 || i == 39 || j == 19 || k == 19;
        if (wall) {
          occupied.push_back(c);
          points.push_back(c);
          covariances.push_back(Eigen::Vector3d(0.3 * 0.3, 0.01 * 0.01, 0.01 * 0.01).asDiagonal());  // lambda 0.09 along x
        } else if (i == 10 || i == 11) {
          sheet.push_back(c);
        } else {
          empty.push_back(c);
        }
      }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  map.Integrate(points, covariances, {});
  ASSERT_GT(map.NumFrontier(), 0u);
  const EmbreeDevice device;
  const MapScene scene(device, map);
  const Pose pose = Pose::FromPositionYawPitch({0.31, 0.52, 0.47}, 0.0, 0.0);  // off the voxel faces
  PinholeCamera camera = SmallRangeCamera();
  NbvCostOptions paper, near_sheet, through;
  paper.rays_x = near_sheet.rays_x = through.rays_x = 16;
  paper.rays_y = near_sheet.rays_y = through.rays_y = 12;
  near_sheet.look_through = 0.15;
  through.look_through = 0.5;
  const std::vector<RayResult> a = NbvCostEvaluator(scene, camera, paper).CastView(pose);
  const std::vector<RayResult> b = NbvCostEvaluator(scene, camera, near_sheet).CastView(pose);
  const std::vector<RayResult> c = NbvCostEvaluator(scene, camera, through).CastView(pose);
  const std::vector<RayResult> c_reference = ReferenceNbvCost(map, camera, through).CastView(pose);
  std::size_t sheet_rays = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].kind, b[i].kind) << i;
    EXPECT_EQ(a[i].key, b[i].key) << i;
    EXPECT_EQ(c[i].kind, HitKind::kOccupied) << "ray " << i << " should see a wall through the sheet";
    EXPECT_EQ(c[i].kind, c_reference[i].kind) << i;  // (the key may differ on a ray along two walls' shared edge)
    EXPECT_NEAR(c[i].cost, c_reference[i].cost, 1e-6) << i;
    if (a[i].kind != HitKind::kFrontier) continue;
    ++sheet_rays;
    EXPECT_EQ(a[i].cost, paper.gamma);
    EXPECT_GE(CentreAtResolution(r, UnpackKey(c[i].key)).x(), 0.6) << "ray " << i << " stopped before the sheet's far side";
    EXPECT_LT(c[i].cost, paper.gamma) << i;
  }
  EXPECT_GT(sheet_rays, a.size() / 2);
  NbvCostOptions bad;
  bad.look_through = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

// The look-through rule on the random maps, with sheets of unobserved space one to three voxels
// thick added inside the room: the fast path equals the reference walk except on grazing rays,
// and the rule changes the first hit of many rays (the comparison exercises it).
TEST(NbvCostTest, LookingThroughEqualsTheReferenceWalkExceptGrazingRays) {
  const EmbreeDevice device;
  std::size_t rays = 0, disagreements = 0, changed = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    RandomMap random(seed);
    std::vector<Eigen::Vector3d> sheets;
    const double r = random.map.resolution();
    for (int j = 2; j < 48; ++j)
      for (int k = 2; k < 28; ++k) {
        for (int i = 20; i < 20 + int(seed); ++i) sheets.emplace_back(r * i + r / 2, r * j + r / 2, r * k + r / 2);
        sheets.emplace_back(r * (j + 5) + r / 2, r * 25 + r / 2, r * k + r / 2);  // across y too
      }
    std::vector<Eigen::Vector3d> empty_sheets;
    for (const Eigen::Vector3d& p : sheets)
      if (random.map.StateAt(p) == VoxelState::kEmpty) empty_sheets.push_back(p);
    random.map.SetVoxelStates(empty_sheets, VoxelState::kUnobserved);
    const MapScene scene(device, random.map);
    NbvCostOptions through;
    through.look_through = 0.6;
    const NbvCostEvaluator fast(scene, SmallRangeCamera(), through), paper(scene, SmallRangeCamera());
    const ReferenceNbvCost reference(random.map, SmallRangeCamera(), through);
    const std::vector<double> costs = fast.Evaluate(random.poses);
    for (std::size_t p = 0; p < random.poses.size(); ++p) {
      if (random.map.StateAt(random.poses[p].position) != VoxelState::kEmpty) continue;
      const auto a = fast.CastView(random.poses[p]);
      const auto b = reference.CastView(random.poses[p]);
      const auto before = paper.CastView(random.poses[p]);
      double sum = 0;
      for (std::size_t i = 0; i < a.size(); ++i) {
        ++rays;
        sum += a[i].cost;
        changed += a[i].key != before[i].key;
        if (a[i].kind != b[i].kind || a[i].key != b[i].key) {
          ++disagreements;
          continue;
        }
        EXPECT_NEAR(a[i].cost, b[i].cost, 1e-6) << "pose " << p << " ray " << i;
      }
      EXPECT_EQ(costs[p], sum / double(a.size())) << "pose " << p;
    }
  }
  const double fraction = double(disagreements) / double(rays);
  RecordProperty("grazing_ray_fraction", std::to_string(fraction));
  EXPECT_LT(fraction, 0.005) << disagreements << " of " << rays << " rays disagree";
  EXPECT_GT(changed, rays / 20) << "the sheets should change many first hits";
}

TEST(NbvCostTest, PipelinedEvaluateIsTheMeanOfCastViewBitForBit) {
  const RandomMap random(5);
  const EmbreeDevice device;
  const MapScene scene(device, random.map);
  const NbvCostEvaluator evaluator(scene, SmallRangeCamera());
  const std::vector<double> costs = evaluator.Evaluate(random.poses);
  std::size_t occupied_rays = 0;
  for (std::size_t p = 0; p < random.poses.size(); ++p) {
    std::vector<double> ray_costs;
    for (const RayResult& r : evaluator.CastView(random.poses[p])) {
      ray_costs.push_back(r.cost);
      occupied_rays += r.kind == HitKind::kOccupied;
    }
    EXPECT_EQ(costs[p], ViewCost(ray_costs)) << "pose " << p;
  }
  EXPECT_GT(occupied_rays, random.poses.size() * 100);  // the comparison is about psi, not gamma
  // Views of fewer rays than the pipeline has stages, and around its lags: the drain after the loop.
  for (int rays = 1; rays <= 9; ++rays) {
    NbvCostOptions options;
    options.rays_x = rays;
    options.rays_y = 1;
    const NbvCostEvaluator few(scene, SmallRangeCamera(), options);
    const std::vector<double> few_costs = few.Evaluate(random.poses);
    for (std::size_t p = 0; p < random.poses.size(); ++p) {
      std::vector<double> ray_costs;
      for (const RayResult& r : few.CastView(random.poses[p])) ray_costs.push_back(r.cost);
      ASSERT_EQ(ray_costs.size(), std::size_t(rays));
      EXPECT_EQ(few_costs[p], ViewCost(ray_costs)) << rays << " rays, pose " << p;
    }
  }
}

TEST(NbvCostTest, OneAndTwoThreadsGiveBitIdenticalCosts) {
  const RandomMap random(4);
  const EmbreeDevice device;
  const MapScene scene(device, random.map);
  NbvCostOptions one, two;
  one.threads = 1;
  two.threads = 2;
  two.grain = 1;
  std::vector<Pose> poses;
  for (int r = 0; r < 10; ++r) poses.insert(poses.end(), random.poses.begin(), random.poses.end());
  const auto a = NbvCostEvaluator(scene, SmallRangeCamera(), one).Evaluate(poses);
  const auto b = NbvCostEvaluator(scene, SmallRangeCamera(), two).Evaluate(poses);
  EXPECT_EQ(a, b);
  for (double c : a) {
    EXPECT_GE(c, 0.0);
    EXPECT_LE(c, 1.0);
  }
}

TEST(NbvCostTest, GammaForRaysThatSeeNothing) {
  VoxelMap map;
  const EmbreeDevice device;
  const MapScene scene(device, map);  // empty map: every ray sees nothing
  NbvCostOptions options;
  options.gamma = 0.3;
  const NbvCostEvaluator evaluator(scene, PinholeCamera{}, options);
  const Pose pose = Pose::FromPositionYawPitch({0, 0, 0}, 0.0);
  EXPECT_NEAR(evaluator.Evaluate(std::vector<Pose>{pose})[0], 0.3, 1e-12);  // 768 x 0.3 / 768
}

TEST(NbvCostTest, BadPosesAndCameraInsideAnOccupiedVoxel) {
  const RandomMap random(5);
  const EmbreeDevice device;
  const MapScene scene(device, random.map);
  const NbvCostEvaluator evaluator(scene, SmallRangeCamera());
  Pose nan = random.poses[0];
  nan.position.x() = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Pose> with_nan = {random.poses[0], nan};
  try {
    evaluator.Evaluate(with_nan);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pose 1"), std::string::npos);
  }
  // Documented value: with near = 0, a camera inside an occupied voxel sees that voxel on every
  // ray (the ray starts inside the box), as OctoMap's castRay does.
  PinholeCamera touching = SmallRangeCamera();
  touching.near = 0.0;
  VoxelKey inside_key{};
  random.map.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& k) { inside_key = k; });
  const Pose inside = Pose::FromPositionYawPitch(random.map.CentreOf(inside_key), 0.3);
  const auto rays = NbvCostEvaluator(scene, touching).CastView(inside);
  for (const auto& r : rays) {
    EXPECT_EQ(r.kind, HitKind::kOccupied);
    EXPECT_EQ(r.key, PackKey(inside_key));
  }
  EXPECT_NEAR(NbvCostEvaluator(scene, touching).Evaluate(std::vector<Pose>{inside})[0],
              ReferenceNbvCost(random.map, touching).Evaluate(inside), 1e-6);
}

// The rays' first hits and costs as a vector: equal vectors mean the scene answers the same.
std::vector<RayResult> CastAll(const MapScene& scene, const std::vector<Pose>& poses) {
  const NbvCostEvaluator evaluator(scene, SmallRangeCamera());
  std::vector<RayResult> all;
  for (const Pose& pose : poses) {
    const std::vector<RayResult> rays = evaluator.CastView(pose);
    all.insert(all.end(), rays.begin(), rays.end());
  }
  return all;
}

// Embree's allocations fail while this monitor is installed: a real out-of-memory during a build.
bool RefuseAllocations(void*, ssize_t bytes, bool) { return bytes <= 0; }

TEST(MapSceneTest, AFailingRebuildLeavesTheOldSceneAnsweringAsBefore) {
  const EmbreeDevice device;
  const RandomMap first(3), second(4);
  MapScene scene(device, first.map);
  const std::vector<RayResult> before = CastAll(scene, first.poses);
  const std::size_t boxes = scene.num_boxes();
  rtcSetDeviceMemoryMonitorFunction(device.get(), RefuseAllocations, nullptr);
  EXPECT_THROW(scene.Rebuild(second.map), std::runtime_error);
  rtcSetDeviceMemoryMonitorFunction(device.get(), nullptr, nullptr);
  EXPECT_EQ(scene.num_boxes(), boxes);
  const std::vector<RayResult> after = CastAll(scene, first.poses);
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    ASSERT_EQ(after[i].kind, before[i].kind) << "ray " << i;
    ASSERT_EQ(after[i].key, before[i].key) << "ray " << i;
    ASSERT_EQ(after[i].cost, before[i].cost) << "ray " << i;
  }
  // And the scene still follows a map once the device can allocate again.
  scene.Rebuild(second.map);
  const MapScene fresh(device, second.map);
  EXPECT_EQ(scene.num_boxes(), fresh.num_boxes());
  EXPECT_NE(scene.num_boxes(), boxes);
}

}  // namespace
}  // namespace scenic
