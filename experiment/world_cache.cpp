#include "experiment/world_cache.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <type_traits>
#include <unistd.h>

#include "experiment/world.h"

namespace scenic {

namespace {

constexpr char kMagic[8] = {'S', 'C', 'N', 'W', 'L', 'D', '0', '1'};

std::string Hex(std::uint64_t value) {
  std::ostringstream out;
  out << std::hex << std::setw(16) << std::setfill('0') << value;
  return out.str();
}

// The bytes of the running executable, hashed once per process.
std::uint64_t ExecutableHash() {
  static const std::uint64_t hash = [] {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    if (!in) throw std::runtime_error("world cache: cannot read /proc/self/exe to key the cache");
    std::uint64_t h = Fnv1a64(nullptr, 0);
    std::vector<char> buffer(1 << 20);
    while (in.read(buffer.data(), std::streamsize(buffer.size())) || in.gcount() > 0)
      h = Fnv1a64(buffer.data(), std::size_t(in.gcount()), h);
    return h;
  }();
  return hash;
}

void Put(std::ostream& out, const Eigen::Vector3d& p) { out << p.x() << ' ' << p.y() << ' ' << p.z(); }

void PutPose(std::ostream& out, const Pose& pose) {
  Put(out, pose.position);
  const Eigen::Quaterniond& q = pose.rotation;
  out << ' ' << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z();
}

// A payload: plain values appended as bytes, read back in the same order.
class Writer {
 public:
  template <typename T>
  void Value(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  void Point(const Eigen::Vector3d& p) {
    Value(p.x());
    Value(p.y());
    Value(p.z());
  }
  void Points(const std::vector<Eigen::Vector3d>& points) {
    Value(std::uint64_t(points.size()));
    for (const Eigen::Vector3d& p : points) Point(p);
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

class Reader {
 public:
  explicit Reader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  T Value() {
    T value;
    if (at_ + sizeof(T) > bytes_.size()) throw std::out_of_range("payload ends early");
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  Eigen::Vector3d Point() {
    const double x = Value<double>(), y = Value<double>(), z = Value<double>();
    return {x, y, z};
  }
  std::uint64_t Count(std::size_t bytes_each) {
    const auto count = Value<std::uint64_t>();
    if (count > (bytes_.size() - at_) / bytes_each) throw std::out_of_range("a count beyond the payload");
    return count;
  }
  std::vector<Eigen::Vector3d> Points() {
    std::vector<Eigen::Vector3d> points(Count(3 * sizeof(double)));
    for (Eigen::Vector3d& p : points) p = Point();
    return points;
  }
  bool AtEnd() const { return at_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  std::size_t at_ = 0;
};

std::string Payload(const WorldCacheEntry& e) {
  Writer w;
  w.Value(std::uint64_t(e.dataset.size()));
  for (const Pose& pose : e.dataset) {
    w.Point(pose.position);
    for (double c : {pose.rotation.w(), pose.rotation.x(), pose.rotation.y(), pose.rotation.z()}) w.Value(c);
  }
  w.Value(std::int64_t(e.dataset_poses));
  w.Points(e.reachable.nodes);
  w.Value(e.reachable.spacing);
  w.Value(std::uint8_t(e.reachable.open_at.has_value()));
  w.Point(e.reachable.open_at.value_or(Eigen::Vector3d::Zero()));
  const SnapErrors& s = e.random_snapping;
  w.Value(std::uint64_t(s.count));
  for (double v : {s.position_median, s.position_p90, s.rotation_median, s.rotation_p90}) w.Value(v);
  w.Points(e.truth);
  w.Value(std::uint64_t(e.mesh_samples));
  w.Value(std::uint64_t(e.truth_viewpoints));
  return w.bytes();
}

WorldCacheEntry ParsePayload(const std::string& bytes) {
  Reader r(bytes);
  WorldCacheEntry e;
  e.dataset.resize(r.Count(7 * sizeof(double)));
  for (Pose& pose : e.dataset) {
    pose.position = r.Point();
    const double w = r.Value<double>(), x = r.Value<double>(), y = r.Value<double>(), z = r.Value<double>();
    pose.rotation = Eigen::Quaterniond(w, x, y, z);
  }
  e.dataset_poses = int(r.Value<std::int64_t>());
  e.reachable.nodes = r.Points();
  e.reachable.spacing = r.Value<double>();
  const bool open = r.Value<std::uint8_t>() != 0;
  const Eigen::Vector3d open_at = r.Point();
  if (open) e.reachable.open_at = open_at;
  SnapErrors& s = e.random_snapping;
  s.count = std::size_t(r.Value<std::uint64_t>());
  s.position_median = r.Value<double>(), s.position_p90 = r.Value<double>();
  s.rotation_median = r.Value<double>(), s.rotation_p90 = r.Value<double>();
  e.truth = r.Points();
  e.mesh_samples = std::size_t(r.Value<std::uint64_t>());
  e.truth_viewpoints = std::size_t(r.Value<std::uint64_t>());
  if (!r.AtEnd()) throw std::out_of_range("bytes after the payload");
  return e;
}

}  // namespace

std::uint64_t Fnv1a64(const void* data, std::size_t size, std::uint64_t hash) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) hash = (hash ^ bytes[i]) * 1099511628211ull;
  return hash;
}

std::string WorldCacheKey(const TriangleMesh& mesh, const ExperimentOptions& options) {
  std::ostringstream key;
  key << std::setprecision(17);
  key << "scenic world cache, format 1\nexecutable " << Hex(ExecutableHash()) << '\n';
  std::uint64_t mesh_hash = Fnv1a64(mesh.vertices.data(), mesh.vertices.size() * sizeof(mesh.vertices[0]));
  mesh_hash = Fnv1a64(mesh.triangles.data(), mesh.triangles.size() * sizeof(mesh.triangles[0]), mesh_hash);
  key << "mesh " << Hex(mesh_hash) << ' ' << mesh.vertices.size() << " vertices " << mesh.triangles.size() << " triangles\n";
  const DatasetOptions d = DatasetFor(options);
  key << "dataset poses " << d.poses << " clearance " << d.clearance << " sweeps " << d.sweeps << " lanes " << d.lane_spacing
      << " yaw_period " << d.yaw_period << " height_period " << d.height_period << " max_pitch " << d.max_pitch
      << " pitch_period " << d.pitch_period << " fixed_height " << d.fixed_height << " height " << d.height << " seed "
      << d.seed << '\n';
  key << "bounds ";
  if (options.mission.region) {
    Put(key, options.mission.region->min);
    key << ' ';
    Put(key, options.mission.region->max);
  } else {
    key << "none";
  }
  key << "\nstart";
  for (const Pose& pose : options.start) {
    key << ' ';
    PutPose(key, pose);
  }
  key << "\nscaling " << options.dataset_scaling << " snap_rotation_weight " << options.snap_rotation_weight
      << " snap_to_dataset " << options.snap_to_dataset << " visibility_cell " << options.visibility_cell << '\n';
  return key.str();
}

std::filesystem::path WorldCacheFile(const std::filesystem::path& folder, const std::string& key) {
  return folder / ("world-" + Hex(Fnv1a64(key.data(), key.size())) + ".bin");
}

std::optional<WorldCacheEntry> LoadWorldCache(const std::filesystem::path& file, const std::string& key,
                                              std::string* why_not) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    *why_not = "no cache file";
    return std::nullopt;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    Reader r(bytes);
    for (char c : kMagic)
      if (r.Value<char>() != c) throw std::out_of_range("not a world cache file of this format");
    const std::uint64_t key_size = r.Count(1);
    std::string stored_key(key_size, '\0');
    for (char& c : stored_key) c = r.Value<char>();
    if (stored_key != key) {
      *why_not = "the file holds another world (its key differs)";
      return std::nullopt;
    }
    const std::uint64_t payload_size = r.Count(1);
    std::string payload(payload_size, '\0');
    for (char& c : payload) c = r.Value<char>();
    if (r.Value<std::uint64_t>() != Fnv1a64(payload.data(), payload.size()) || !r.AtEnd())
      throw std::out_of_range("checksum mismatch");
    std::optional<WorldCacheEntry> entry = ParsePayload(payload);
    std::error_code ignored;  // least recently used: a hit renews the file
    std::filesystem::last_write_time(file, std::filesystem::file_time_type::clock::now(), ignored);
    return entry;
  } catch (const std::out_of_range& e) {
    *why_not = std::string("corrupt (") + e.what() + ")";
    return std::nullopt;
  }
}

void SaveWorldCache(const std::filesystem::path& file, const std::string& key, const WorldCacheEntry& entry) {
  const std::string payload = Payload(entry);
  Writer header;
  for (char c : kMagic) header.Value(c);
  header.Value(std::uint64_t(key.size()));
  std::filesystem::create_directories(file.parent_path());
  const std::filesystem::path temporary = file.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << header.bytes() << key;
    Writer sizes;
    sizes.Value(std::uint64_t(payload.size()));
    out << sizes.bytes() << payload;
    Writer checksum;
    checksum.Value(Fnv1a64(payload.data(), payload.size()));
    out << checksum.bytes();
    out.close();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(temporary, ignored);
      throw std::runtime_error("world cache: cannot write " + temporary.string());
    }
  }
  std::filesystem::rename(temporary, file);
  TrimWorldCache(file.parent_path());
}

void TrimWorldCache(const std::filesystem::path& folder, std::uintmax_t max_bytes) {
  struct File {
    std::filesystem::path path;
    std::filesystem::file_time_type used;
    std::uintmax_t bytes;
  };
  std::vector<File> files;
  std::uintmax_t total = 0;
  std::error_code error;
  for (const auto& item : std::filesystem::directory_iterator(folder, error)) {
    const std::string name = item.path().filename().string();
    if (!item.is_regular_file() || name.rfind("world-", 0) != 0 || item.path().extension() != ".bin") continue;
    files.push_back({item.path(), item.last_write_time(), item.file_size()});
    total += files.back().bytes;
  }
  std::sort(files.begin(), files.end(), [](const File& a, const File& b) { return a.used < b.used; });
  for (const File& f : files) {
    if (total <= max_bytes) break;
    if (std::filesystem::remove(f.path, error)) total -= f.bytes;
  }
}

}  // namespace scenic
