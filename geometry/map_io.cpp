// Map persistence: one file holding OctoMap's tree data (OcTree::writeData, log-odds preserved) and the
// point store, behind a header with a magic, a format version, the payload length and a 64-bit
// FNV-1a checksum. Layout (little endian):
//   "SCENICMP" | u32 version | u64 payload_length | u64 fnv1a64(payload) | payload
//   payload = options (6 x f64, i32) | u64 tree_length | tree bytes
//           | u64 voxel_count | voxel_count x (u64 packed key | u32 n | n x point)
//   point   = 3 x f64 mean | 6 x f64 covariance (xx xy xz yy yz zz) | u32 observations
#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "geometry/file_io.h"
#include "geometry/voxel_map.h"

#include "geometry/file_io.h"

namespace scenic {
namespace {

static_assert(std::endian::native == std::endian::little, "map files are little endian");

constexpr char kMagic[8] = {'S', 'C', 'E', 'N', 'I', 'C', 'M', 'P'};
constexpr std::uint32_t kFormatVersion = 1;
constexpr std::size_t kHeaderSize = 8 + 4 + 8 + 8;

std::uint64_t Fnv1a64(const char* data, std::size_t size) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= std::uint8_t(data[i]);
    hash *= 0x100000001b3ull;
  }
  return hash;
}

template <typename T>
void Put(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

class Reader {
 public:
  Reader(const char* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T value;
    std::memcpy(&value, data_ + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::string GetBytes(std::size_t n) {
    Need(n);
    std::string bytes(data_ + offset_, n);
    offset_ += n;
    return bytes;
  }
  bool AtEnd() const { return offset_ == size_; }

 private:
  void Need(std::size_t n) const {
    if (n > size_ - offset_) throw std::runtime_error("map file is corrupted: payload ends early");
  }
  const char* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

}  // namespace

std::string VoxelMap::Serialize() const {
  std::string payload;
  Put(&payload, options_.resolution);
  Put(&payload, options_.probability_hit);
  Put(&payload, options_.probability_miss);
  Put(&payload, options_.clamp_min);
  Put(&payload, options_.clamp_max);
  Put(&payload, options_.association_gate);
  Put(&payload, std::int32_t(options_.max_points_per_voxel));
  std::ostringstream tree_stream;
  // The node data only (log-odds kept); resolution and settings live in our own header.
  if (!tree_->writeData(tree_stream)) throw std::runtime_error("OctoMap failed to serialise the tree");
  const std::string tree_bytes = tree_stream.str();
  Put(&payload, std::uint64_t(tree_bytes.size()));
  payload += tree_bytes;
  std::vector<std::uint64_t> keys;
  keys.reserve(points_.size());
  for (const auto& [key, points] : points_) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  Put(&payload, std::uint64_t(keys.size()));
  for (std::uint64_t key : keys) {
    const std::vector<MapPoint>& points = points_.at(key);
    Put(&payload, key);
    Put(&payload, std::uint32_t(points.size()));
    for (const MapPoint& p : points) {
      for (int i = 0; i < 3; ++i) Put(&payload, p.mean(i));
      const Eigen::Matrix3d& c = p.covariance;
      for (double v : {c(0, 0), c(0, 1), c(0, 2), c(1, 1), c(1, 2), c(2, 2)}) Put(&payload, v);
      Put(&payload, p.observations);
    }
  }
  std::string bytes(kMagic, sizeof(kMagic));
  Put(&bytes, kFormatVersion);
  Put(&bytes, std::uint64_t(payload.size()));
  Put(&bytes, Fnv1a64(payload.data(), payload.size()));
  bytes += payload;
  return bytes;
}

VoxelMap VoxelMap::Deserialize(const std::string& bytes) {
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw std::runtime_error("not a Scenic map file (bad magic)");
  if (bytes.size() < kHeaderSize) throw std::runtime_error("map file is truncated (incomplete header)");
  Reader header(bytes.data() + sizeof(kMagic), kHeaderSize - sizeof(kMagic));
  const auto version = header.Get<std::uint32_t>();
  if (version != kFormatVersion) {
    throw std::runtime_error("unsupported map file version " + std::to_string(version) +
                             " (this build reads version " + std::to_string(kFormatVersion) + ")");
  }
  const auto payload_length = header.Get<std::uint64_t>();
  const auto checksum = header.Get<std::uint64_t>();
  if (bytes.size() - kHeaderSize < payload_length)
    throw std::runtime_error("map file is truncated: " + std::to_string(bytes.size() - kHeaderSize) +
                             " of " + std::to_string(payload_length) + " payload bytes");
  if (bytes.size() - kHeaderSize > payload_length)
    throw std::runtime_error("map file has trailing bytes after the payload");
  const char* payload = bytes.data() + kHeaderSize;
  if (Fnv1a64(payload, payload_length) != checksum)
    throw std::runtime_error("map file is corrupted (checksum mismatch)");

  Reader in(payload, payload_length);
  VoxelMapOptions options;
  options.resolution = in.Get<double>();
  options.probability_hit = in.Get<double>();
  options.probability_miss = in.Get<double>();
  options.clamp_min = in.Get<double>();
  options.clamp_max = in.Get<double>();
  options.association_gate = in.Get<double>();
  options.max_points_per_voxel = in.Get<std::int32_t>();
  VoxelMap map(options);  // Check()s the options

  const auto tree_length = in.Get<std::uint64_t>();
  const std::string tree_bytes = in.GetBytes(tree_length);
  std::istringstream tree_stream(tree_bytes);
  if (tree_length > 0) {
    map.tree_->readData(tree_stream);
    if (!tree_stream || std::size_t(tree_stream.tellg()) != tree_bytes.size())
      throw std::runtime_error("map file is corrupted: the octree does not parse");
  }
  const auto voxel_count = in.Get<std::uint64_t>();
  for (std::uint64_t v = 0; v < voxel_count; ++v) {
    const auto key = in.Get<std::uint64_t>();
    const auto n = in.Get<std::uint32_t>();
    if (n == 0 || n > std::uint32_t(options.max_points_per_voxel))
      throw std::runtime_error("map file is corrupted: bad point count in a voxel");
    if ((key >> 48) != 0 || map.StateOf(UnpackKey(key)) != VoxelState::kOccupied)
      throw std::runtime_error("map file is corrupted: points stored in a voxel that is not occupied");
    std::vector<MapPoint> points;
    points.reserve(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      Eigen::Vector3d mean;
      for (int j = 0; j < 3; ++j) mean(j) = in.Get<double>();
      double c[6];
      for (double& x : c) x = in.Get<double>();
      Eigen::Matrix3d covariance;
      covariance << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
      const auto observations = in.Get<std::uint32_t>();
      if (!mean.allFinite() || !IsSymmetricPositiveDefinite(covariance) || observations == 0)
        throw std::runtime_error("map file is corrupted: invalid point");
      points.push_back(MakeMapPoint(mean, covariance, observations));
    }
    map.num_points_ += points.size();
    if (!map.points_.emplace(key, std::move(points)).second)
      throw std::runtime_error("map file is corrupted: voxel listed twice");
  }
  if (!in.AtEnd()) throw std::runtime_error("map file is corrupted: unexpected bytes at the end");
  map.RebuildDerivedState();
  return map;
}

void VoxelMap::Save(const std::filesystem::path& path) const { WriteFileAtomically(path, Serialize()); }

void VoxelMap::Load(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw std::runtime_error("cannot open map file " + path.string());
  std::ostringstream contents;
  contents << file.rdbuf();
  if (file.bad()) throw std::runtime_error("cannot read map file " + path.string());
  try {
    *this = Deserialize(contents.str());
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

}  // namespace scenic
