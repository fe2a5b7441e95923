// The benchmark room shared by bench_raycast and (later) bench_planning: a 10 x 8 x 3 m box room
// with floor, walls and ceiling plus 20 random boxes (seed 42), voxelised at 0.05 m, surfaces
// only, 8 points with random covariances per occupied voxel.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "geometry/mesh.h"
#include "geometry/types.h"
#include "geometry/voxel_map.h"

namespace scenic {

struct BenchRoom {
  VoxelMap map;
  std::vector<std::array<int, 6>> boxes;  // cell ranges [i0, i1) x [j0, j1) x [k0, k1)
};

BenchRoom MakeBenchRoom(std::uint64_t seed = 42);
// The same room as triangles (inner faces of the room, the boxes), for rendering.
TriangleMesh BenchRoomMesh(std::uint64_t seed = 42);
// A typical observation of the benchmark room: `count` points with `sigma` noise spread over
// y in [y0, y1], z in [z0, z1] on the inner face of the x = 10 m wall, seen from `origins`.
// Returns the map's report.
IntegrationReport IntegrateWallObservation(VoxelMap* map, std::size_t count, double sigma, double y0, double y1,
                                           double z0, double z1, std::span<const Eigen::Vector3d> origins,
                                           std::uint64_t seed = 5);

// Poses with random yaw, pitch 0, in free space with `clearance` metres of clearance.
std::vector<Pose> RandomFreePoses(const VoxelMap& map, std::size_t count, std::uint64_t seed, double clearance = 0.2);

}  // namespace scenic
