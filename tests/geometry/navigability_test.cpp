#include "geometry/navigability.h"

#include <algorithm>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + 0.025, kRes * j + 0.025, kRes * k + 0.025}; }

// A box of voxels [x0, x1] x [y0, y1] x [z0, z1] (inclusive indices) set to `state`.
void Fill(VoxelMap* map, int x0, int x1, int y0, int y1, int z0, int z1, VoxelState state) {
  std::vector<Eigen::Vector3d> cells;
  for (int i = x0; i <= x1; ++i)
    for (int j = y0; j <= y1; ++j)
      for (int k = z0; k <= z1; ++k) cells.push_back(Cell(i, j, k));
  map->SetVoxelStates(cells, state);
}

// A corridor along x, free for y in cells [0, 8] (0.45 m wide), walls at y = -1 and y = 9,
// closed by floor and ceiling at z = -1 and z = 9.
VoxelMap MakeCorridor() {
  VoxelMap map;
  Fill(&map, 0, 60, 0, 8, 0, 8, VoxelState::kEmpty);
  Fill(&map, 0, 60, -1, -1, -1, 9, VoxelState::kOccupied);
  Fill(&map, 0, 60, 9, 9, -1, 9, VoxelState::kOccupied);
  Fill(&map, 0, 60, -1, 9, -1, -1, VoxelState::kOccupied);
  Fill(&map, 0, 60, -1, 9, 9, 9, VoxelState::kOccupied);
  return map;
}

TEST(NavigabilityTest, CorridorRobotRadiusJustFits) {
  const VoxelMap map = MakeCorridor();
  // Centre of the corridor: cell (30, 4, 4), 5 cells = 0.25 m from the nearest wall centres.
  const Eigen::Vector3d centre = Cell(30, 4, 4);
  const double h = kRes * std::sqrt(3.0) / 2.0;
  NavigabilityOptions fits;
  fits.robot_radius = 0.25 - h - 1e-6;  // clearance just under the distance to the walls
  EXPECT_TRUE(Navigability(map, fits).IsPositionFree(centre));
  NavigabilityOptions too_big = fits;
  too_big.robot_radius = 0.25 - h + 1e-6;  // just over
  EXPECT_FALSE(Navigability(map, too_big).IsPositionFree(centre));
  // Off-centre by one cell the fitting robot touches a wall.
  EXPECT_FALSE(Navigability(map, fits).IsPositionFree(Cell(30, 3, 4)));
  // Motions are checked with the clearance inflated by half the sampling step (1.25 cm), so
  // the robot that just fits at rest does not fit in motion; one 2 cm smaller does.
  EXPECT_FALSE(Navigability(map, fits).IsMotionFree(Cell(5, 4, 4), Cell(55, 4, 4)));
  NavigabilityOptions moving = fits;
  moving.robot_radius -= 0.02;
  EXPECT_TRUE(Navigability(map, moving).IsMotionFree(Cell(5, 4, 4), Cell(55, 4, 4)));
  EXPECT_FALSE(Navigability(map, moving).IsMotionFree(Cell(30, 4, 4), Cell(30, 12, 4)));
}

TEST(NavigabilityTest, BlockedCorridorAndUnobservedSpace) {
  VoxelMap map = MakeCorridor();
  NavigabilityOptions options;
  options.robot_radius = 0.1;
  const Navigability before(map, options);
  EXPECT_TRUE(before.IsMotionFree(Cell(5, 4, 4), Cell(55, 4, 4)));
  Fill(&map, 30, 30, 0, 8, 0, 8, VoxelState::kOccupied);  // a wall across the corridor
  const Navigability after(map, options);
  EXPECT_FALSE(after.IsMotionFree(Cell(5, 4, 4), Cell(55, 4, 4)));
  EXPECT_TRUE(after.IsMotionFree(Cell(5, 4, 4), Cell(25, 4, 4)));

  // The corridor's open ends (x < 0, x > 60) are unobserved: free unless configured otherwise.
  EXPECT_TRUE(after.IsPositionFree(Cell(-8, 4, 4)));
  options.unobserved_is_obstacle = true;
  const Navigability cautious(map, options);
  EXPECT_FALSE(cautious.IsPositionFree(Cell(-8, 4, 4)));
  EXPECT_FALSE(cautious.IsPositionFree(Cell(1, 4, 4)));  // within the clearance of the frontier
  EXPECT_TRUE(cautious.IsPositionFree(Cell(10, 4, 4)));
  EXPECT_FALSE(cautious.IsPositionFree({std::numeric_limits<double>::quiet_NaN(), 0, 0}));
}

TEST(NavigabilityTest, ReachabilityAcrossAWallWithADoor) {
  VoxelMap map;
  // Two rooms of 20 x 20 x 12 cells separated by a wall at x = 20 with a door of 8 x 10 cells.
  Fill(&map, 0, 40, 0, 19, 0, 11, VoxelState::kEmpty);
  Fill(&map, 20, 20, 0, 19, 0, 11, VoxelState::kOccupied);
  Fill(&map, -1, 41, -1, 20, -1, -1, VoxelState::kOccupied);
  Fill(&map, -1, 41, -1, 20, 12, 12, VoxelState::kOccupied);
  Fill(&map, -1, -1, -1, 20, 0, 11, VoxelState::kOccupied);
  Fill(&map, 41, 41, -1, 20, 0, 11, VoxelState::kOccupied);
  Fill(&map, 0, 40, -1, -1, 0, 11, VoxelState::kOccupied);
  Fill(&map, 0, 40, 20, 20, 0, 11, VoxelState::kOccupied);
  NavigabilityOptions options;
  options.robot_radius = 0.1;
  // Closed wall: the far room is unreachable.
  {
    const Navigability navigability(map, options);
    const auto reachable = navigability.ReachableFrom(Cell(10, 10, 6));
    ASSERT_EQ(reachable.status, Navigability::ReachStatus::kOk);
    EXPECT_TRUE(reachable.Contains(*map.KeyOf(Cell(10, 10, 6))));
    EXPECT_FALSE(reachable.Contains(*map.KeyOf(Cell(30, 10, 6))));
  }
  Fill(&map, 20, 20, 6, 13, 0, 9, VoxelState::kEmpty);  // the door
  const Navigability navigability(map, options);
  const auto reachable = navigability.ReachableFrom(Cell(10, 10, 6));
  ASSERT_EQ(reachable.status, Navigability::ReachStatus::kOk);
  EXPECT_TRUE(reachable.Contains(*map.KeyOf(Cell(30, 10, 6))));
  // Every reachable voxel is empty and passes the point query; a sample of the rest that is
  // empty and free must be on the other side of an obstacle (here: none, both rooms connect).
  std::size_t free_empty = 0;
  map.ForEachVoxel(VoxelState::kEmpty, [&](const VoxelKey& key) {
    if (navigability.IsPositionFree(map.CentreOf(key))) ++free_empty;
  });
  EXPECT_EQ(reachable.voxels.size(), free_empty);
  for (std::uint64_t packed : reachable.voxels) {
    ASSERT_EQ(map.StateOf(UnpackKey(packed)), VoxelState::kEmpty);
    ASSERT_TRUE(navigability.IsPositionFree(map.CentreOf(UnpackKey(packed))));
  }
  // A door too narrow for a bigger robot.
  options.robot_radius = 0.2;  // clearance 0.243 m > half the door (0.2 m)
  EXPECT_FALSE(Navigability(map, options).ReachableFrom(Cell(10, 10, 6)).Contains(*map.KeyOf(Cell(30, 10, 6))));
  EXPECT_EQ(Navigability(map, options).ReachableFrom(Cell(20, 0, 0)).status,
            Navigability::ReachStatus::kStartBlocked);

  // A shared free grid (one distance transform for several starts) gives every start the same
  // set and status as its own search; a grid of other options is refused.
  const Navigability big(map, options);
  const SharedFreeGrid shared(map, options);
  for (const Eigen::Vector3d& start : {Cell(10, 10, 6), Cell(30, 10, 6), Cell(20, 0, 0), Cell(90, 0, 0)}) {
    const Navigability::Reachable own = big.ReachableFrom(start), searched = big.ReachableFrom(shared.Get(), start);
    EXPECT_EQ(searched.status, own.status);
    EXPECT_EQ(searched.voxels, own.voxels);
  }
  EXPECT_THROW(navigability.ReachableFrom(shared.Get(), Cell(10, 10, 6)), std::invalid_argument);  // radius 0.1 vs 0.2
}

// A region (the experiment's --bounds): positions and motions outside it are never free, the
// reachable set stays in it and equals the point query's free voxels inside it, and a free grid
// of another region is refused.
TEST(NavigabilityTest, RegionKeepsTheRobotInside) {
  const VoxelMap map = MakeCorridor();
  NavigabilityOptions options;
  options.robot_radius = 0.1;
  options.region = AlignedBox{{0, 0, 0}, {1.0, 0.45, 0.45}};  // the corridor's first metre
  const Navigability navigability(map, options);
  EXPECT_TRUE(navigability.IsPositionFree(Cell(10, 4, 4)));
  EXPECT_FALSE(navigability.IsPositionFree(Cell(30, 4, 4)));  // free in the map, outside the region
  EXPECT_TRUE(navigability.IsMotionFree(Cell(5, 4, 4), Cell(15, 4, 4)));
  EXPECT_FALSE(navigability.IsMotionFree(Cell(5, 4, 4), Cell(30, 4, 4)));
  const auto reachable = navigability.ReachableFrom(Cell(10, 4, 4));
  ASSERT_EQ(reachable.status, Navigability::ReachStatus::kOk);
  std::size_t free_inside = 0;
  map.ForEachVoxel(VoxelState::kEmpty, [&](const VoxelKey& key) {
    if (navigability.IsPositionFree(map.CentreOf(key))) ++free_inside;
  });
  EXPECT_GT(free_inside, 0u);
  EXPECT_EQ(reachable.voxels.size(), free_inside);
  for (std::uint64_t packed : reachable.voxels) ASSERT_TRUE(options.InRegion(map.CentreOf(UnpackKey(packed))));
  EXPECT_EQ(navigability.ReachableFrom(Cell(30, 4, 4)).status, Navigability::ReachStatus::kStartBlocked);
  NavigabilityOptions other = options;
  other.region->max.x() = 2.0;
  EXPECT_THROW(navigability.ReachableFrom(Navigability(map, other).ComputeFreeGrid(), Cell(10, 4, 4)), std::invalid_argument);
  other.region->max.x() = -1;  // min > max
  EXPECT_THROW(Navigability(map, other), std::invalid_argument);
}

// Two sizes: one whose passes fit in one task, one split over many (the lines run in parallel).
TEST(NavigabilityTest, DistanceTransformMatchesBruteForce) {
  for (const Eigen::Vector3i& dims : {Eigen::Vector3i(13, 9, 7), Eigen::Vector3i(47, 31, 23)}) {
    const int nx = dims.x(), ny = dims.y(), nz = dims.z();
    std::vector<float> grid(std::size_t(nx * ny * nz), std::numeric_limits<float>::infinity());
    std::mt19937 rng(5);
    std::vector<Eigen::Vector3i> obstacles;
    for (int i = 0; i < 6 + nx / 4; ++i) {
      const Eigen::Vector3i c(int(rng() % nx), int(rng() % ny), int(rng() % nz));
      obstacles.push_back(c);
      grid[std::size_t(c.x() + nx * (c.y() + ny * c.z()))] = 0;
    }
    SquaredDistanceTransform3d(&grid, nx, ny, nz);
    for (int z = 0; z < nz; ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          int best = 1 << 30;
          for (const auto& o : obstacles) best = std::min(best, (o - Eigen::Vector3i(x, y, z)).squaredNorm());
          ASSERT_EQ(grid[std::size_t(x + nx * (y + ny * z))], float(best)) << x << " " << y << " " << z;
        }
  }
}

// The scanline fill against breadth-first search on random grids from sparse to dense (around
// the percolation threshold the components are the most convoluted), thin grids and every start.
TEST(NavigabilityTest, ConnectedCellsEqualsBreadthFirstSearch) {
  std::mt19937 rng(11);
  int compared = 0;
  std::ptrdiff_t largest = 0;
  for (const Eigen::Vector3i& d : {Eigen::Vector3i(1, 1, 1), Eigen::Vector3i(9, 1, 1), Eigen::Vector3i(1, 8, 5),
                                  Eigen::Vector3i(17, 13, 11), Eigen::Vector3i(32, 24, 16)}) {
    const int dims[3] = {d.x(), d.y(), d.z()};
    const std::size_t n = std::size_t(d.prod());
    for (double open_share : {0.2, 0.35, 0.5, 0.7, 0.95}) {
      std::bernoulli_distribution open_cell(open_share);
      std::vector<std::uint8_t> open(n);
      for (auto& c : open) c = open_cell(rng) ? 1 : 0;
      for (int trial = 0; trial < 6; ++trial) {
        const std::size_t start = std::size_t(rng() % n);
        const std::vector<std::uint8_t> fast = ConnectedCells(open, dims, start), oracle = ConnectedCellsBreadthFirst(open, dims, start);
        ASSERT_EQ(fast, oracle) << d.transpose() << " share " << open_share << " start " << start;
        ++compared;
        largest = std::max(largest, std::ptrdiff_t(std::count(oracle.begin(), oracle.end(), 1)));
      }
    }
  }
  EXPECT_EQ(compared, 150);
  EXPECT_GT(largest, 6144);  // some component fills most of the largest grid (not only closed starts and single cells)
  // A closed start gives nothing; a grid of the wrong size or a start outside it is refused.
  const int dims[3] = {4, 3, 2};
  std::vector<std::uint8_t> open(24, 1);
  open[5] = 0;
  const std::vector<std::uint8_t> from_closed = ConnectedCells(open, dims, 5), from_open = ConnectedCells(open, dims, 0);
  EXPECT_EQ(std::count(from_closed.begin(), from_closed.end(), 1), 0);
  EXPECT_EQ(std::count(from_open.begin(), from_open.end(), 1), 23);
  EXPECT_THROW(ConnectedCells(open, dims, 24), std::invalid_argument);
  open.pop_back();
  EXPECT_THROW(ConnectedCells(open, dims, 0), std::invalid_argument);
  EXPECT_THROW(ConnectedCellsBreadthFirst(open, dims, 0), std::invalid_argument);
}

// An agent amid reconstruction outliers: occupied voxels 0.15 m and 0.25 m (between the clearance,
// 0.243 m, and the motion check's inflated clearance, 0.256 m) from it, and one 0.5 m away. After
// ClearRobotFootprint it can stand and move out, the far voxel is untouched, and the report lists
// exactly the changes.
TEST(ClearRobotFootprintTest, FreesTheBodyAndWhatTheMotionCheckNeedsOnly) {
  VoxelMap map;
  Fill(&map, 0, 30, 0, 30, 0, 30, VoxelState::kEmpty);
  const Eigen::Vector3d agent = Cell(15, 15, 15);
  Fill(&map, 18, 18, 15, 15, 15, 15, VoxelState::kOccupied);  // 0.15 m
  Fill(&map, 15, 15, 20, 20, 15, 15, VoxelState::kOccupied);  // 0.25 m
  Fill(&map, 15, 15, 15, 15, 25, 25, VoxelState::kOccupied);  // 0.50 m
  const NavigabilityOptions options;  // 0.2 m robot
  {
    const Navigability before(map, options);
    ASSERT_FALSE(before.IsPositionFree(agent));
  }
  const IntegrationReport report = ClearRobotFootprint(&map, agent, options);
  EXPECT_EQ(report.state_changes.size(), 2u);
  const Navigability after(map, options);
  EXPECT_TRUE(after.IsPositionFree(agent));
  EXPECT_TRUE(after.IsMotionFree(agent, agent + Eigen::Vector3d(-0.3, 0, 0)));
  EXPECT_EQ(map.StateAt(Cell(15, 15, 25)), VoxelState::kOccupied);
  EXPECT_EQ(map.StateAt(Cell(18, 15, 15)), VoxelState::kEmpty);
  EXPECT_TRUE(ClearRobotFootprint(&map, agent, options).state_changes.empty());  // nothing left to do
  EXPECT_TRUE(ClearRobotFootprint(&map, Eigen::Vector3d(1e9, 0, 0), options).state_changes.empty());
  EXPECT_TRUE(ClearRobotFootprint(&map, Eigen::Vector3d(NAN, 0, 0), options).state_changes.empty());
}

}  // namespace
}  // namespace scenic
