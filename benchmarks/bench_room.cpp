#include "benchmarks/bench_room.h"

#include <random>

#include <Eigen/Geometry>

#include "geometry/navigability.h"

namespace scenic {
namespace {

constexpr int kNx = 200, kNy = 160, kNz = 60;
constexpr double kRes = 0.05;

std::vector<std::array<int, 6>> RandomBoxes(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> size(6, 30), x(2, kNx - 34), y(2, kNy - 34), height(6, 40);
  std::vector<std::array<int, 6>> boxes;
  for (int b = 0; b < 20; ++b) {
    const int i0 = x(rng), j0 = y(rng);
    boxes.push_back({i0, i0 + size(rng), j0, j0 + size(rng), 1, 1 + height(rng)});
  }
  return boxes;
}

}  // namespace

BenchRoom MakeBenchRoom(std::uint64_t seed) {
  VoxelMapOptions options;
  options.resolution = kRes;
  options.association_gate = 0;  // the benchmark wants exactly 8 distinct points per voxel
  BenchRoom room{VoxelMap(options), RandomBoxes(seed)};
  std::vector<char> occupied(std::size_t(kNx) * kNy * kNz, 0);
  auto at = [](int i, int j, int k) { return std::size_t(i) + std::size_t(kNx) * (std::size_t(j) + std::size_t(kNy) * std::size_t(k)); };
  for (int k = 0; k < kNz; ++k)
    for (int j = 0; j < kNy; ++j)
      for (int i = 0; i < kNx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == kNx - 1 || j == kNy - 1 || k == kNz - 1) occupied[at(i, j, k)] = 1;
  for (const auto& b : room.boxes)
    for (int k = b[4]; k < b[5]; ++k)
      for (int j = b[2]; j < b[3]; ++j)
        for (int i = b[0]; i < b[1]; ++i)
          if (i == b[0] || i == b[1] - 1 || j == b[2] || j == b[3] - 1 || k == b[4] || k == b[5] - 1)
            occupied[at(i, j, k)] = 1;
  std::vector<Eigen::Vector3d> empty_cells, occupied_cells;
  for (int k = 0; k < kNz; ++k)
    for (int j = 0; j < kNy; ++j)
      for (int i = 0; i < kNx; ++i)
        (occupied[at(i, j, k)] ? occupied_cells : empty_cells)
            .emplace_back(kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2);
  room.map.SetVoxelStates(empty_cells, VoxelState::kEmpty);
  room.map.SetVoxelStates(occupied_cells, VoxelState::kOccupied);

  std::mt19937_64 rng(seed + 1);
  std::uniform_real_distribution<double> u(-0.5, 0.5), sigma(0.005, 0.05);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (const Eigen::Vector3d& c : occupied_cells) {
    for (int p = 0; p < 8; ++p) {
      points.push_back(c + 0.9 * kRes * Eigen::Vector3d(u(rng), u(rng), u(rng)));
      const Eigen::Matrix3d rotation =
          Eigen::Quaterniond(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
      const Eigen::Vector3d s(sigma(rng), sigma(rng), sigma(rng));
      covariances.push_back(rotation * s.cwiseAbs2().asDiagonal() * rotation.transpose());
    }
  }
  room.map.Integrate(points, covariances, {});
  return room;
}

TriangleMesh BenchRoomMesh(std::uint64_t seed) {
  TriangleMesh mesh;
  const double lx = kNx * kRes, ly = kNy * kRes, lz = kNz * kRes, t = kRes;
  mesh.Append(MakeBox({0, 0, 0}, {lx, ly, t}));
  mesh.Append(MakeBox({0, 0, lz - t}, {lx, ly, lz}));
  mesh.Append(MakeBox({0, 0, 0}, {t, ly, lz}));
  mesh.Append(MakeBox({lx - t, 0, 0}, {lx, ly, lz}));
  mesh.Append(MakeBox({0, 0, 0}, {lx, t, lz}));
  mesh.Append(MakeBox({0, ly - t, 0}, {lx, ly, lz}));
  for (const auto& b : RandomBoxes(seed))
    mesh.Append(MakeBox({kRes * b[0], kRes * b[2], kRes * b[4]}, {kRes * b[1], kRes * b[3], kRes * b[5]}));
  return mesh;
}

IntegrationReport IntegrateWallObservation(VoxelMap* map, std::size_t count, double sigma, double y0, double y1,
                                           double z0, double z1, std::span<const Eigen::Vector3d> origins,
                                           std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uy(y0, y1), uz(z0, z1);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (std::size_t i = 0; i < count; ++i) {
    points.emplace_back(kNx * kRes - kRes / 2 + noise(rng), uy(rng), uz(rng));
    covariances.push_back(Eigen::Matrix3d::Identity() * sigma * sigma);
  }
  return map->Integrate(points, covariances, origins);
}

std::vector<Pose> RandomFreePoses(const VoxelMap& map, std::size_t count, std::uint64_t seed, double clearance) {
  NavigabilityOptions options;
  options.robot_radius = clearance;
  const Navigability navigability(map, options);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0.1, 9.9), y(0.1, 7.9), z(0.1, 2.9), yaw(-M_PI, M_PI);
  std::vector<Pose> poses;
  while (poses.size() < count) {
    const Eigen::Vector3d p(x(rng), y(rng), z(rng));
    if (!navigability.IsPositionFree(p)) continue;
    poses.push_back(Pose::FromPositionYawPitch(p, yaw(rng)));
  }
  return poses;
}

}  // namespace scenic
