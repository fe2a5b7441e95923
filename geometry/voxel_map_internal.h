// Helpers of the voxel map shared by its query part (voxel_map.cpp) and its update part
// (voxel_map_update.cpp); not part of the public interface.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <utility>
#include <vector>

#include "geometry/voxel_map.h"

namespace scenic::voxel_map_detail {


inline double MaxEigenvalue(const MapPoint& p) { return double(p.lambda_e.norm()); }

// A set of voxel keys inside a key bounding box, as a dense bitmap: concurrent insertion without
// locks or hashing, and iteration in PackKey order (z, then y, then x) without sorting.
class KeyBitmap {
 public:
  static constexpr std::size_t kMaxCells = std::size_t(1) << 31;  // 256 MiB of bits

  KeyBitmap(const std::array<int, 3>& lo, const std::array<int, 3>& hi) : lo_(lo) {
    for (std::size_t a = 0; a < 3; ++a) dims_[a] = std::size_t(std::max(0, hi[a] - lo[a] + 1));
    words_.assign((Cells() + 63) / 64, 0);
  }
  std::size_t Cells() const { return dims_[0] * dims_[1] * dims_[2]; }
  bool Contains(const VoxelKey& k) const {
    for (std::size_t a = 0; a < 3; ++a)
      if (int(k[int(a)]) < lo_[a] || std::size_t(int(k[int(a)]) - lo_[a]) >= dims_[a]) return false;
    return true;
  }
  // Thread safe. Precondition: Contains(k).
  void Insert(const VoxelKey& k) {
    const std::size_t cell = Cell(k);
    const std::uint64_t bit = std::uint64_t(1) << (cell & 63);
    std::atomic_ref<std::uint64_t> word(words_[cell >> 6]);
    if (!(word.load(std::memory_order_relaxed) & bit)) word.fetch_or(bit, std::memory_order_relaxed);
  }
  std::vector<std::uint64_t> SortedKeys() const {
    std::vector<std::uint64_t> keys;
    for (std::size_t w = 0; w < words_.size(); ++w) {
      for (std::uint64_t bits = words_[w]; bits != 0; bits &= bits - 1) {
        const std::size_t cell = (w << 6) + std::size_t(std::countr_zero(bits));
        const std::size_t x = cell % dims_[0], y = (cell / dims_[0]) % dims_[1], z = cell / (dims_[0] * dims_[1]);
        keys.push_back(PackKey(VoxelKey(std::uint16_t(lo_[0] + int(x)), std::uint16_t(lo_[1] + int(y)),
                                        std::uint16_t(lo_[2] + int(z)))));
      }
    }
    return keys;
  }

 private:
  std::size_t Cell(const VoxelKey& k) const {
    return std::size_t(int(k[0]) - lo_[0]) +
           dims_[0] * (std::size_t(int(k[1]) - lo_[1]) + dims_[1] * std::size_t(int(k[2]) - lo_[2]));
  }
  std::array<int, 3> lo_;
  std::array<std::size_t, 3> dims_{};
  std::vector<std::uint64_t> words_;
};

// Key bounding box of packed keys, grown by `margin` (clamped to the key range).
inline std::pair<std::array<int, 3>, std::array<int, 3>> KeyBounds(const std::vector<std::uint64_t>& keys, int margin) {
  std::array<int, 3> lo{0xffff, 0xffff, 0xffff}, hi{0, 0, 0};
  for (std::uint64_t packed : keys) {
    const VoxelKey k = UnpackKey(packed);
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], int(k[int(a)]));
      hi[a] = std::max(hi[a], int(k[int(a)]));
    }
  }
  for (std::size_t a = 0; a < 3; ++a) {
    lo[a] = std::max(0, lo[a] - margin);
    hi[a] = std::min(0xffff, hi[a] + margin);
  }
  return {lo, hi};
}

inline std::size_t BoxCells(const std::array<int, 3>& lo, const std::array<int, 3>& hi) {
  std::size_t cells = 1;
  for (std::size_t a = 0; a < 3; ++a) cells *= std::size_t(std::max(0, hi[a] - lo[a] + 1));
  return cells;
}


}  // namespace scenic::voxel_map_detail
