#include "planning/smc_goal.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

// A closed box room of nx x ny x nz cells (shell occupied, inside empty). Each occupied voxel
// gets one point whose covariance is chosen by `covariance_of(i, j, k)`. Cells for which
// `unobserved(i, j, k)` holds are left unobserved (inside and shell).
template <typename CovarianceOf, typename Unobserved>
VoxelMap MakeRoom(int nx, int ny, int nz, CovarianceOf covariance_of, Unobserved unobserved) {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, occupied, points;
  std::vector<Eigen::Matrix3d> covariances;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        if (unobserved(i, j, k)) continue;
        const bool shell = i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
        if (shell) {
          occupied.push_back(Cell(i, j, k));
          points.push_back(Cell(i, j, k));
          covariances.push_back(covariance_of(i, j, k));
        } else {
          empty.push_back(Cell(i, j, k));
        }
      }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  map.Integrate(points, covariances, {});
  return map;
}

Eigen::Matrix3d Diagonal(double sx, double sy, double sz) { return Eigen::Vector3d(sx * sx, sy * sy, sz * sz).asDiagonal(); }

SmcOptions SmallOptions(int particles = 600) {
  SmcOptions options;
  options.particles = particles;
  options.navigability.robot_radius = 0.1;
  return options;
}

struct Scene {
  EmbreeDevice device;
  std::unique_ptr<MapScene> scene;
  std::unique_ptr<NbvCostEvaluator> evaluator;
  Scene(const VoxelMap& map, double gamma) {
    scene = std::make_unique<MapScene>(device, map);
    NbvCostOptions options;
    options.gamma = gamma;
    options.rays_x = 16;
    options.rays_y = 12;
    evaluator = std::make_unique<NbvCostEvaluator>(*scene, PinholeCamera{}, options);
  }
};

TEST(SmcGoalTest, ParticleWeightIsEq1) {
  EXPECT_DOUBLE_EQ(ParticleWeight(0.25), 0.75);  // w = 1 - C_view
  EXPECT_DOUBLE_EQ(ParticleWeight(1.0), 0.0);
  EXPECT_DOUBLE_EQ(ParticleWeight(0.0), 1.0);
}

// One wall (x = max) holds points uncertain along y, in the wall's plane (as after oblique
// views); the rest is certain. The goal looks at that wall, along a direction near perpendicular
// to the points' major axis (eq. 2's minimum).
TEST(SmcGoalTest, GoalLooksAtTheUncertainWallPerpendicularToTheMajorAxis) {
  const int nx = 60, ny = 60, nz = 40;
  const VoxelMap map = MakeRoom(nx, ny, nz,
      [&](int i, int, int) { return i == nx - 1 ? Diagonal(0.005, 0.1, 0.005) : Diagonal(0.005, 0.005, 0.006); },
      [](int, int, int) { return false; });
  Scene scene(map, 0.7);
  SmcGoalEstimator smc(SmallOptions());
  const Navigability navigability(map, SmallOptions().navigability);
  for (int iteration = 0; iteration < 4; ++iteration) {
    const SmcIterationReport report = smc.Iterate(map, *scene.evaluator, Cell(30, 30, 20), iteration == 0);
    ASSERT_EQ(report.status, SmcIterationReport::Status::kOk);
    // The goal is one a planner accepts (this failed for particles off their voxel's centre).
    EXPECT_TRUE(navigability.IsPositionFree(smc.goal()->pose.position)) << "iteration " << iteration;
  }
  const Particle goal = *smc.goal();
  const Eigen::Vector3d axis = goal.pose.OpticalAxis();
  EXPECT_GT(axis.x(), std::cos(30.0 * M_PI / 180)) << "goal looks along " << axis.transpose();
  EXPECT_LT(std::abs(axis.y()), std::sin(30.0 * M_PI / 180));  // near perpendicular to e = y
  EXPECT_LT(goal.cost, 0.6);
}

// Half of the room (x >= 1.5 m) is unobserved; the known walls hold points of moderate
// uncertainty (lambda = 1 along z). gamma = 0 pulls the goal towards unobserved space, gamma = 1
// towards re-observing known geometry (figure 7).
TEST(SmcGoalTest, GammaTradesExplorationForRefinement) {
  const int nx = 60, ny = 60, nz = 40;
  const VoxelMap map = MakeRoom(nx, ny, nz, [](int, int, int) { return Diagonal(0.02, 0.02, 0.05); },
                                [](int i, int, int) { return i >= 30; });
  ASSERT_GT(map.NumFrontier(), 100u);
  for (double gamma : {0.0, 1.0}) {
    Scene scene(map, gamma);
    SmcGoalEstimator smc(SmallOptions());
    for (int iteration = 0; iteration < 4; ++iteration)
      ASSERT_EQ(smc.Iterate(map, *scene.evaluator, Cell(15, 30, 20), iteration == 0).status, SmcIterationReport::Status::kOk);
    // What the goal view sees: the fraction of its rays that end in unobserved space.
    const auto rays = scene.evaluator->CastView(smc.goal()->pose);
    double unobserved = 0;
    for (const RayResult& r : rays) unobserved += r.kind != HitKind::kOccupied;
    unobserved /= double(rays.size());
    RecordProperty(gamma == 0.0 ? "unobserved_fraction_gamma0" : "unobserved_fraction_gamma1", std::to_string(unobserved));
    if (gamma == 0.0) {
      EXPECT_GT(unobserved, 0.6) << "gamma 0 should look into the unobserved half";
    } else {
      EXPECT_LT(unobserved, 0.1) << "gamma 1 should look at known geometry";
    }
  }
}

// A room split by a wall: the far side is sealed off. No particle is ever in an occupied voxel or
// in the sealed part; the three parts have the configured sizes; the set keeps its spread.
TEST(SmcGoalTest, ParticlesStayInReachableSpaceAndPartsHaveTheirSizes) {
  const int nx = 60, ny = 40, nz = 30;
  VoxelMap map = MakeRoom(nx, ny, nz, [](int, int, int) { return Diagonal(0.01, 0.01, 0.02); },
                          [](int, int, int) { return false; });
  std::vector<Eigen::Vector3d> wall;
  for (int j = 0; j < ny; ++j)
    for (int k = 0; k < nz; ++k) wall.push_back(Cell(40, j, k));
  map.SetVoxelStates(wall, VoxelState::kOccupied);
  Scene scene(map, 0.7);
  SmcOptions options = SmallOptions(1000);
  options.keep_best_fraction = 0.1;
  options.resample_fraction = 0.6;
  SmcGoalEstimator smc(options);
  for (int iteration = 0; iteration < 5; ++iteration) {
    const SmcIterationReport report = smc.Iterate(map, *scene.evaluator, Cell(20, 20, 15), iteration == 0);
    ASSERT_EQ(report.status, SmcIterationReport::Status::kOk);
    EXPECT_EQ(report.kept_best, 100u);
    EXPECT_EQ(report.resampled, 600u);
    EXPECT_EQ(report.uniform, 300u);
    EXPECT_GT(report.spread, 0.4) << "the set collapsed";
    for (const Particle& p : smc.particles()) {
      ASSERT_EQ(map.StateAt(p.pose.position), VoxelState::kEmpty);
      ASSERT_LT(p.pose.position.x(), 40 * kRes) << "particle in the sealed part";
      ASSERT_NEAR(p.pose.Pitch(), 0.0, 1e-9);  // yaw space
      ASSERT_NEAR(p.weight, 1.0 - p.cost, 1e-15);
    }
  }
  std::mt19937_64 rng(3);
  for (int s = 0; s < 200; ++s) EXPECT_TRUE(smc.Reachable(smc.SampleForPlanner(&rng).position));
}

// After an observation changes the map, re-scoring only the particles whose frustum touches a
// changed voxel gives exactly what a full re-scoring gives, and saves rays.
TEST(SmcGoalTest, IncrementalRescoringEqualsFullRescoring) {
  const int nx = 60, ny = 60, nz = 40;
  VoxelMap map_a = MakeRoom(nx, ny, nz, [](int, int, int) { return Diagonal(0.01, 0.01, 0.03); },
                            [](int, int, int) { return false; });
  VoxelMap map_b = VoxelMap::Deserialize(map_a.Serialize());
  Scene scene_a(map_a, 0.7), scene_b(map_b, 0.7);
  SmcGoalEstimator incremental(SmallOptions(800)), full(SmallOptions(800));
  incremental.Iterate(map_a, *scene_a.evaluator, Cell(30, 30, 20), true);
  full.Iterate(map_b, *scene_b.evaluator, Cell(30, 30, 20), true);
  // New, more certain points on a patch of the y = 0 wall.
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (int i = 5; i < 20; ++i)
    for (int k = 5; k < 15; ++k) {
      points.push_back(Cell(i, 0, k) + Eigen::Vector3d(0.004, 0.003, -0.002));
      covariances.push_back(Diagonal(0.002, 0.002, 0.002));
    }
  const Eigen::Vector3d origin[1] = {Cell(12, 20, 10)};
  const IntegrationReport change = map_a.Integrate(points, covariances, origin);
  map_b.Integrate(points, covariances, origin);
  ASSERT_FALSE(change.points_changed.empty());
  scene_a.scene->Rebuild(map_a);
  scene_b.scene->Rebuild(map_b);
  const SmcIterationReport a = incremental.Iterate(map_a, *scene_a.evaluator, Cell(30, 30, 20), true, &change);
  const SmcIterationReport b = full.Iterate(map_b, *scene_b.evaluator, Cell(30, 30, 20), true, nullptr);
  RecordProperty("incremental_rescored", std::to_string(a.rescored_particles));
  EXPECT_EQ(b.rescored_particles, 800u);
  EXPECT_LT(a.rescored_particles, 800u);
  EXPECT_GT(a.rays_saved, 0u);
  ASSERT_EQ(incremental.particles().size(), full.particles().size());
  for (std::size_t i = 0; i < full.particles().size(); ++i) {
    EXPECT_EQ(incremental.particles()[i].cost, full.particles()[i].cost) << i;
    EXPECT_EQ(incremental.particles()[i].pose.position, full.particles()[i].pose.position) << i;
  }
}

// ExcludeFromGoal: the goal is chosen again at once, outside the excluded view's tolerances, as
// the best of the rest (no eligible particle weighs more), while every particle keeps its eq. 1
// weight; a view excluded with huge tolerances excludes everything and the goal is then the best
// of all; bad input throws and excludes nothing.
TEST(SmcGoalTest, AnExcludedViewIsNeverTheGoalAgain) {
  const int nx = 60, ny = 60, nz = 40;
  const VoxelMap map = MakeRoom(nx, ny, nz, [](int, int, int) { return Diagonal(0.02, 0.02, 0.05); },
                                [](int i, int, int) { return i >= 30; });
  Scene scene(map, 0.7);
  SmcGoalEstimator smc(SmallOptions());
  for (int iteration = 0; iteration < 3; ++iteration)
    ASSERT_EQ(smc.Iterate(map, *scene.evaluator, Cell(15, 30, 20), iteration == 0).status, SmcIterationReport::Status::kOk);
  const Particle first = *smc.goal();
  double best_weight = 0;
  for (const Particle& p : smc.particles()) best_weight = std::max(best_weight, p.weight);
  EXPECT_EQ(first.weight, best_weight);
  const double position_tolerance = 0.15, angle_tolerance = 0.5;
  smc.ExcludeFromGoal(first.pose, position_tolerance, angle_tolerance);
  EXPECT_EQ(smc.excluded_views(), 1u);
  auto excluded = [&](const Pose& pose) {
    return (pose.position - first.pose.position).norm() <= position_tolerance &&
           pose.rotation.angularDistance(first.pose.rotation) <= angle_tolerance;
  };
  const Particle second = *smc.goal();
  EXPECT_FALSE(excluded(second.pose));
  for (const Particle& p : smc.particles()) {
    ASSERT_NEAR(p.weight, 1.0 - p.cost, 1e-15);
    if (!excluded(p.pose)) {
      ASSERT_LE(p.weight, second.weight);
    }
  }
  // It stays excluded through later iterations on the same map.
  for (int iteration = 0; iteration < 3; ++iteration) {
    ASSERT_EQ(smc.Iterate(map, *scene.evaluator, Cell(15, 30, 20), false).status, SmcIterationReport::Status::kOk);
    EXPECT_FALSE(excluded(smc.goal()->pose)) << "iteration " << iteration;
  }
  smc.ExcludeFromGoal(first.pose, 100.0, 10.0);  // every particle
  double weight_now = 0;
  for (const Particle& p : smc.particles()) weight_now = std::max(weight_now, p.weight);
  EXPECT_EQ(smc.goal()->weight, weight_now);
  Pose nan = first.pose;
  nan.position.x() = std::nan("");
  EXPECT_THROW(smc.ExcludeFromGoal(nan, 0.1, 0.1), std::invalid_argument);
  EXPECT_THROW(smc.ExcludeFromGoal(first.pose, -1, 0.1), std::invalid_argument);
  EXPECT_EQ(smc.excluded_views(), 2u);
}

// Every view costs the same (a map whose every ray meets unobserved space costs exactly gamma):
// the goal is then a tie. Without nearest_tie it is the first particle in the set; with it, the
// particle nearest the agent, which the test finds by brute force over the set. SplitCost: views
// with x < split cost 0.7 and the others 0.9 (with no split, every view 0.7).
class SplitCost : public ViewCostEvaluator {
 public:
  explicit SplitCost(double split = std::numeric_limits<double>::infinity()) : split_(split) {}
  std::vector<double> Evaluate(std::span<const Pose> poses) const override {
    std::vector<double> costs;
    for (const Pose& p : poses) costs.push_back(everywhere || p.position.x() < split_ ? 0.7 : 0.9);
    return costs;
  }
  std::size_t rays_per_view() const override { return 1; }
  const PinholeCamera& camera() const override { return camera_; }
  bool everywhere = false;  // every view costs 0.7 (a new region has become as good as the old one)

 private:
  double split_;
  PinholeCamera camera_;
};

TEST(SmcGoalTest, OfEqualCostsTheGoalIsTheFirstOrWithNearestTieTheNearest) {
  const VoxelMap map = MakeRoom(60, 60, 40, [](int, int, int) { return Diagonal(0.02, 0.02, 0.05); },
                                [](int, int, int) { return false; });
  const SplitCost cost;
  const Eigen::Vector3d agent = Cell(10, 10, 20);
  for (bool nearest : {false, true}) {
    SmcOptions options = SmallOptions();
    options.nearest_tie = nearest;
    SmcGoalEstimator smc(options);
    for (int iteration = 0; iteration < 3; ++iteration)
      ASSERT_EQ(smc.Iterate(map, cost, agent, iteration == 0).status, SmcIterationReport::Status::kOk);
    const std::vector<Particle>& set = smc.particles();
    std::size_t expected = 0;
    for (std::size_t i = 0; nearest && i < set.size(); ++i)
      if ((set[i].pose.position - agent).norm() < (set[expected].pose.position - agent).norm()) expected = i;
    const Eigen::Vector3d goal = smc.goal()->pose.position;  // moved to its voxel's centre
    EXPECT_LE((goal - set[expected].pose.position).cwiseAbs().maxCoeff(), kRes / 2 + 1e-12) << "nearest_tie " << nearest;
    EXPECT_EQ(smc.goal()->pose.rotation.coeffs(), set[expected].pose.rotation.coeffs());
    if (nearest) {  // a hand check that "nearest" means something here: most particles lie farther
      std::size_t farther = 0;
      for (const Particle& p : set) farther += (p.pose.position - agent).norm() > (goal - agent).norm() + kRes;
      EXPECT_GT(farther, set.size() * 9 / 10);
    }
  }
}

TEST(SmcGoalTest, StateSpacesAndBadInput) {
  const VoxelMap map = MakeRoom(40, 40, 40, [](int, int, int) { return Diagonal(0.01, 0.01, 0.02); },
                                [](int, int, int) { return false; });
  Scene scene(map, 0.7);
  SmcOptions se2 = SmallOptions(300);
  se2.state_space.space = StateSpace::kSe2;
  se2.state_space.se2_height = Cell(0, 0, 20).z();
  SmcGoalEstimator ground(se2);
  ASSERT_EQ(ground.Iterate(map, *scene.evaluator, Cell(20, 20, 20), true).status, SmcIterationReport::Status::kOk);
  for (const Particle& p : ground.particles()) EXPECT_DOUBLE_EQ(p.pose.position.z(), se2.state_space.se2_height);
  SmcOptions se3 = SmallOptions(300);
  se3.state_space.space = StateSpace::kSe3;
  se3.state_space.max_pitch = 0.5;
  SmcGoalEstimator flying(se3);
  ASSERT_EQ(flying.Iterate(map, *scene.evaluator, Cell(20, 20, 20), true).status, SmcIterationReport::Status::kOk);
  double largest_pitch = 0;
  for (const Particle& p : flying.particles()) largest_pitch = std::max(largest_pitch, std::abs(p.pose.Pitch()));
  EXPECT_LE(largest_pitch, 0.5 + 1e-9);
  EXPECT_GT(largest_pitch, 0.3);
  // An agent inside a wall: a status, and nothing changes.
  SmcGoalEstimator blocked(SmallOptions(100));
  EXPECT_EQ(blocked.Iterate(map, *scene.evaluator, Cell(0, 20, 20), true).status, SmcIterationReport::Status::kAgentBlocked);
  EXPECT_TRUE(blocked.particles().empty());
  SmcOptions bad = SmallOptions();
  bad.keep_best_fraction = 0.6;
  bad.resample_fraction = 0.6;
  EXPECT_THROW(SmcGoalEstimator{bad}, std::invalid_argument);
  // Deterministic for a seed.
  SmcGoalEstimator again(se3);
  again.Iterate(map, *scene.evaluator, Cell(20, 20, 20), true);
  for (std::size_t i = 0; i < again.particles().size(); ++i)
    EXPECT_EQ(again.particles()[i].pose.position, flying.particles()[i].pose.position);
}


// SmcOptions::random_tie, hand-built: the best views tie in the half x < split for three
// iterations, then everywhere. The goal that still ties is kept through the change; once it is
// excluded, the first in the set is again one of the old half's (the oldest tied particles lead
// I_p), while random_tie draws it among all the ties, so over seeds some land in the new half.
TEST(SmcGoalTest, WithRandomTieANewGoalIsDrawnAmongTheTiesAndAGoalThatTiesIsKept) {
  const VoxelMap map = MakeRoom(60, 60, 40, [](int, int, int) { return Diagonal(0.02, 0.02, 0.05); },
                                [](int, int, int) { return false; });
  const Eigen::Vector3d agent = Cell(10, 10, 20);
  const double split = Cell(30, 0, 0).x();
  int new_half[2] = {0, 0};
  const int seeds = 40;
  for (bool random : {false, true}) {
    for (int seed = 1; seed <= seeds; ++seed) {
      SplitCost cost(split);
      SmcOptions options = SmallOptions();
      options.random_tie = random;
      options.seed = std::uint64_t(seed);
      SmcGoalEstimator smc(options);
      for (int iteration = 0; iteration < 3; ++iteration)
        ASSERT_EQ(smc.Iterate(map, cost, agent, iteration == 0).status, SmcIterationReport::Status::kOk);
      const Particle before = *smc.goal();
      ASSERT_LT(before.pose.position.x(), split + kRes);
      EXPECT_EQ(before.weight, 1 - 0.7);
      if (random) {  // the goal leads I_p
        EXPECT_LE((smc.particles()[0].pose.position - before.pose.position).cwiseAbs().maxCoeff(), kRes / 2 + 1e-12);
      }
      cost.everywhere = true;
      ASSERT_EQ(smc.Iterate(map, cost, agent, true).status, SmcIterationReport::Status::kOk);
      if (random) {  // still tied: kept
        EXPECT_EQ(smc.goal()->pose.position, before.pose.position) << "seed " << seed;
        EXPECT_EQ(smc.goal()->pose.rotation.coeffs(), before.pose.rotation.coeffs());
      }
      smc.ExcludeFromGoal(smc.goal()->pose, kRes, 0.01);  // the particle lies within its voxel of the goal
      const Particle after = *smc.goal();
      EXPECT_EQ(after.weight, 1 - 0.7);
      EXPECT_GT((after.pose.position - before.pose.position).norm() + after.pose.rotation.angularDistance(before.pose.rotation), 0.0);
      new_half[random] += after.pose.position.x() > split + kRes;
    }
  }
  EXPECT_EQ(new_half[0], 0) << "the first in the set is an old tied particle";
  // The set holds ~22 % of its particles in the new half after one iteration there (I_u and the
  // noisy copies); a uniform draw lands there with that chance: under 3 of 40 has p < 0.01.
  EXPECT_GE(new_half[1], 3) << "random_tie draws among all the ties";
  SmcOptions both = SmallOptions();
  both.nearest_tie = both.random_tie = true;
  try {
    both.Check();
    ADD_FAILURE() << "two tie rules accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("random_tie"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace scenic
