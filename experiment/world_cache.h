// The world's expensive part on disk: the dataset (after scaling), the reachable free space, the
// snapping measured on it and the visible ground truth, so that every run of a scene after the
// first (the seeds of a study, a user's second try) loads them instead of recomputing them. On the
// house that is 41 s of two cores per run; on a user's 12 x 10 m building two minutes.
//
// A cache file is keyed by the text of everything that shapes those results: the executable that
// computes them (a hash of its bytes, so another build never trusts this one's files), the mesh (a
// hash of its vertices and triangles) and every option World reads. The file holds the key text
// itself and a checksum of its payload, so a file that does not match (another key under the same
// name, a truncated or corrupt file, another format) is reported and recomputed, never trusted.
// Files are written atomically (a temporary, then a rename), so runs that share a cache folder
// (a study's parallel runs, Slurm jobs on a shared filesystem) never read a half-written one; two
// runs that miss at once both compute and write the same bytes. A folder is trimmed to
// kMaxWorldCacheBytes, least recently used first.
//
// Determinism: a loaded entry is bit for bit what was computed, so a run's results do not depend
// on whether its world came from the cache.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "experiment/dataset.h"
#include "experiment/experiment.h"
#include "geometry/mesh.h"
#include "geometry/types.h"

namespace scenic {

constexpr std::uintmax_t kMaxWorldCacheBytes = std::uintmax_t(4) << 30;  // 4 GiB per folder

// What World caches: everything it computes but the lazily evaluated cell visibility.
struct WorldCacheEntry {
  std::vector<Pose> dataset;
  int dataset_poses = 0;               // DatasetOptions::poses after scaling
  ReachableSpace reachable;
  SnapErrors random_snapping;
  std::vector<Eigen::Vector3d> truth;  // the visible ground-truth samples
  std::size_t mesh_samples = 0;
  std::size_t truth_viewpoints = 0;
};

// FNV-1a, 64 bits: the cache's file names and checksums (not a defence against forgery: the cache
// is the user's own folder).
std::uint64_t Fnv1a64(const void* data, std::size_t size, std::uint64_t hash = 14695981039346656037ull);

// The key text of a world: the executable's hash, the mesh's and every option World reads.
std::string WorldCacheKey(const TriangleMesh& mesh, const ExperimentOptions& options);

// The file of `key` in `folder`.
std::filesystem::path WorldCacheFile(const std::filesystem::path& folder, const std::string& key);

// The entry stored for `key` in `file`; none, with `*why_not` saying why, when the file is missing
// or does not hold this key's intact entry.
std::optional<WorldCacheEntry> LoadWorldCache(const std::filesystem::path& file, const std::string& key,
                                              std::string* why_not);

// Writes the entry atomically (creating the folder), then trims the folder. Throws
// std::runtime_error when the file cannot be written; the folder is left as it was.
void SaveWorldCache(const std::filesystem::path& file, const std::string& key, const WorldCacheEntry& entry);

// Removes the least recently used cache files of `folder` until they total at most `max_bytes`.
void TrimWorldCache(const std::filesystem::path& folder, std::uintmax_t max_bytes = kMaxWorldCacheBytes);

}  // namespace scenic
