// Writing files so that a reader never sees half a file: the bytes go to a temporary file next to
// the target, are flushed to disk, and the temporary is renamed over the target.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace scenic {

// Throws std::runtime_error (naming the file and the reason) and leaves no temporary behind on
// failure; the target is then unchanged.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

// A point set for viewers (MeshLab, CloudCompare): vertices with optional colours and named float
// properties, and optional edges between vertices (trajectories).
struct PlyPointSet {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<std::uint8_t, 3>> colors;                  // empty or one per point
  std::vector<std::pair<std::string, std::vector<float>>> scalars;  // each empty-free, one per point
  std::vector<std::array<int, 2>> edges;                            // vertex indices
  void Check() const;  // throws std::invalid_argument on mismatched sizes or bad edge indices
};

// Binary little-endian PLY, written atomically.
void SavePly(const PlyPointSet& set, const std::filesystem::path& path);

// A colour ramp for a value in [0, 1] (blue, cyan, green, yellow, red); values outside are clamped.
std::array<std::uint8_t, 3> RampColor(double value);

}  // namespace scenic
