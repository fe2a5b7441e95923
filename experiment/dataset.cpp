#include "experiment/dataset.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <random>
#include <stdexcept>

#include <tbb/parallel_for.h>

#include "geometry/option_check.h"

namespace scenic {
namespace {

constexpr double kGoldenFraction = 0.6180339887498949;  // lane shifts between sweeps
constexpr double kGoldenAngle = 2.399963229728653;      // rad: yaw offset between sweeps

struct RoutePoint {
  Eigen::Vector3d position;
  double yaw_offset;  // the sweep's
  bool jump;          // the segment to this point leaves the sweep (no smooth flight)
};

// The route's corner points: per sweep, serpentine lanes, each a polyline every 0.25 m whose
// height follows a sinusoid with its own phase.
std::vector<RoutePoint> RouteWaypoints(const AlignedBox& box, const DatasetOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  const double z0 = box.min.z(), z1 = box.max.z();
  std::vector<RoutePoint> route;
  for (int sweep = 0; sweep < o.sweeps; ++sweep) {
    const bool along_y = sweep % 2 == 1;
    const double a0 = along_y ? box.min.y() : box.min.x(), a1 = along_y ? box.max.y() : box.max.x();
    const double b0 = along_y ? box.min.x() : box.min.y(), b1 = along_y ? box.max.x() : box.max.y();
    const double shift = std::fmod(sweep * kGoldenFraction, 1.0) * o.lane_spacing;
    const double yaw_offset = sweep * kGoldenAngle;
    bool first_of_sweep = true;
    int lane = 0;
    for (double b = b0 + shift; b <= b1 + 1e-9; b += o.lane_spacing, ++lane) {
      const double lane_phase = phase(rng);
      const int n = std::max(1, int(std::ceil((a1 - a0) / 0.25)));
      for (int k = 0; k <= n; ++k) {
        const double f = double(k) / n;
        const double a = lane % 2 == 0 ? a0 + f * (a1 - a0) : a1 - f * (a1 - a0);
        const double z = o.fixed_height ? o.height
                                        : 0.5 * (z0 + z1) + 0.5 * (z1 - z0) * std::sin(2 * M_PI * a / o.height_period + lane_phase);
        route.push_back({along_y ? Eigen::Vector3d(b, a, z) : Eigen::Vector3d(a, b, z), yaw_offset, first_of_sweep});
        first_of_sweep = false;
      }
    }
  }
  return route;
}

}  // namespace

void DatasetOptions::Check() const {
  const OptionCheckFailure fail("DatasetOptions");
  auto positive = [&](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v)) fail(name, v, "must be finite and positive");
  };
  if (poses < 2) fail("poses", poses, "must be >= 2");
  if (sweeps < 1) fail("sweeps", sweeps, "must be >= 1");
  positive(clearance, "clearance");
  positive(lane_spacing, "lane_spacing");
  positive(yaw_period, "yaw_period");
  positive(height_period, "height_period");
  positive(pitch_period, "pitch_period");
  if (!(max_pitch >= 0 && max_pitch < M_PI / 2)) fail("max_pitch", max_pitch, "must be in [0, pi/2)");
  if (!std::isfinite(height)) fail("height", height, "must be finite");
  if (region && !IsProperBox(*region))
    fail("region", BoxText(*region), "must be finite with min < max on every axis");
}

AlignedBox SceneRegion(const TriangleMesh& scene, const std::optional<AlignedBox>& region) {
  AlignedBox box = scene.Bounds();
  if (!region) return box;
  box.min = box.min.cwiseMax(region->min);
  box.max = box.max.cwiseMin(region->max);
  if (!(box.min.array() < box.max.array()).all())
    throw std::invalid_argument("the region does not overlap the scene's bounding box");
  return box;
}

std::vector<Pose> MakeDataset(const TriangleMesh& scene, const MeshSurface& surface, const DatasetOptions& o) {
  o.Check();
  const AlignedBox bounds = SceneRegion(scene, o.region);
  // Lanes stay inside the bounds less the clearance and a 10 cm allowance for walls and floor slabs.
  AlignedBox box{bounds.min + Eigen::Vector3d(o.clearance + 0.1, o.clearance + 0.1, o.clearance + 0.1),
                 bounds.max - Eigen::Vector3d(o.clearance + 0.1, o.clearance + 0.1, o.clearance + 0.1)};
  if ((box.max - box.min).minCoeff() < 0 && !(o.fixed_height && box.max.x() > box.min.x() && box.max.y() > box.min.y()))
    throw std::runtime_error("MakeDataset: the scene is too small for a dataset");
  const std::vector<RoutePoint> route = RouteWaypoints(box, o);
  // Dense samples (1 cm) that keep the clearance; arc length counted over the whole route.
  struct Sample {
    Eigen::Vector3d position;
    double s, yaw_offset;
  };
  std::vector<Sample> candidates;
  double s = 0;
  for (std::size_t w = 0; w + 1 < route.size(); ++w) {
    if (route[w + 1].jump) continue;  // between sweeps: no flight, no samples
    const Eigen::Vector3d d = route[w + 1].position - route[w].position;
    const int n = std::max(1, int(std::ceil(d.norm() / 0.01)));
    for (int k = 0; k < n; ++k) candidates.push_back({route[w].position + d * (double(k) / n), s + d.norm() * k / n, route[w].yaw_offset});
    s += d.norm();
  }
  std::vector<std::uint8_t> keep(candidates.size());
  tbb::parallel_for(std::size_t(0), candidates.size(),
                    [&](std::size_t i) { keep[i] = surface.Distance(candidates[i].position) >= o.clearance; });
  std::vector<Sample> free;
  for (std::size_t i = 0; i < candidates.size(); ++i)
    if (keep[i]) free.push_back(candidates[i]);
  if (free.size() < 2) throw std::runtime_error("MakeDataset: the scene has no free space for a dataset");
  std::vector<Pose> poses;
  poses.reserve(std::size_t(o.poses));
  for (int i = 0; i < o.poses; ++i) {
    const Sample& p = free[std::size_t(std::lround(double(i) * double(free.size() - 1) / (o.poses - 1)))];
    const double yaw = p.yaw_offset + 2 * M_PI * p.s / o.yaw_period;
    const double pitch = o.fixed_height ? 0.0 : o.max_pitch * std::sin(2 * M_PI * p.s / o.pitch_period);
    poses.push_back(Pose::FromPositionYawPitch(p.position, std::remainder(yaw, 2 * M_PI), pitch));
  }
  return poses;
}

ReachableSpace FindReachableSpace(const TriangleMesh& scene, const MeshSurface& surface, const Eigen::Vector3d& start,
                                  double clearance, double spacing, const std::optional<AlignedBox>& region) {
  if (!(spacing > 0) || !(clearance >= 0)) throw std::invalid_argument("FindReachableSpace: spacing > 0, clearance >= 0");
  const AlignedBox bounds = SceneRegion(scene, region);
  Eigen::Vector3i n;
  for (int a = 0; a < 3; ++a) n(a) = std::max(1, int(std::floor((bounds.max(a) - bounds.min(a)) / spacing)) + 1);
  const std::size_t total = std::size_t(n.x()) * std::size_t(n.y()) * std::size_t(n.z());
  auto position = [&](std::size_t i) {
    const int x = int(i % std::size_t(n.x())), y = int(i / std::size_t(n.x()) % std::size_t(n.y())),
              z = int(i / (std::size_t(n.x()) * std::size_t(n.y())));
    return Eigen::Vector3d(bounds.min + spacing * Eigen::Vector3d(x, y, z));
  };
  std::vector<std::uint8_t> free(total);
  tbb::parallel_for(std::size_t(0), total, [&](std::size_t i) { free[i] = surface.Distance(position(i)) >= clearance; });
  // The free node nearest the start, then a breadth-first flood fill.
  std::size_t seed = total;
  double best = INFINITY;
  for (std::size_t i = 0; i < total; ++i)
    if (free[i] && (position(i) - start).norm() < best) {
      best = (position(i) - start).norm();
      seed = i;
    }
  ReachableSpace space;
  space.spacing = spacing;
  if (seed == total) return space;
  std::vector<std::uint8_t> seen(total, 0);
  std::deque<std::size_t> queue = {seed};
  seen[seed] = 1;
  const long long sx = 1, sy = n.x(), sz = (long long)n.x() * n.y();
  while (!queue.empty()) {
    const std::size_t i = queue.front();
    queue.pop_front();
    space.nodes.push_back(position(i));
    const int x = int(i % std::size_t(n.x())), y = int(i / std::size_t(n.x()) % std::size_t(n.y())),
              z = int(i / (std::size_t(n.x()) * std::size_t(n.y())));
    const int coords[3] = {x, y, z};
    const long long strides[3] = {sx, sy, sz};
    if (!space.open_at)
      for (int a = 0; a < 3; ++a)
        if (coords[a] == 0 || coords[a] == n(a) - 1) space.open_at = position(i);
    for (int a = 0; a < 3; ++a)
      for (int d : {-1, 1}) {
        if (coords[a] + d < 0 || coords[a] + d >= n(a)) continue;
        const std::size_t j = std::size_t((long long)i + d * strides[a]);
        if (free[j] && !seen[j]) {
          seen[j] = 1;
          queue.push_back(j);
        }
      }
  }
  return space;
}

const Pose& SnapToDataset(const std::vector<Pose>& dataset, const Pose& pose, double rotation_weight, const Pose* exclude) {
  if (dataset.empty()) throw std::invalid_argument("SnapToDataset: empty dataset");
  std::size_t best = dataset.size();
  double best_distance = INFINITY;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const double position = (dataset[i].position - pose.position).norm();
    if (position >= best_distance) continue;  // the rotation term only adds
    if (exclude && (dataset[i].position - exclude->position).norm() < 1e-9 &&
        dataset[i].rotation.angularDistance(exclude->rotation) < 1e-9)
      continue;
    const double d = position + rotation_weight * dataset[i].rotation.angularDistance(pose.rotation);
    if (d < best_distance) {
      best_distance = d;
      best = i;
    }
  }
  if (best == dataset.size()) throw std::invalid_argument("SnapToDataset: no dataset pose other than the excluded one");
  return dataset[best];
}

SnapErrors SummariseSnapErrors(std::vector<double> position_errors, std::vector<double> rotation_errors) {
  SnapErrors e;
  e.count = position_errors.size();
  if (e.count == 0) return e;
  auto quantile = [](std::vector<double>& v, double q) {
    const std::size_t k = std::min(v.size() - 1, std::size_t(std::floor(q * double(v.size()))));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
  };
  e.position_median = quantile(position_errors, 0.5);
  e.position_p90 = quantile(position_errors, 0.9);
  e.rotation_median = quantile(rotation_errors, 0.5);
  e.rotation_p90 = quantile(rotation_errors, 0.9);
  return e;
}

SnapErrors MeasureSnapping(const std::vector<Pose>& dataset, const ReachableSpace& space, const MeshSurface& surface,
                           double clearance, double rotation_weight, int count, std::uint64_t seed,
                           const double* fixed_height) {
  if (space.nodes.empty() || count < 1) throw std::invalid_argument("MeasureSnapping: no reachable space or count < 1");
  // Draw the poses first (sequentially: deterministic), then snap them in parallel.
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> node(0, space.nodes.size() - 1);
  std::uniform_real_distribution<double> jitter(-0.5 * space.spacing, 0.5 * space.spacing), yaw(-M_PI, M_PI);
  std::vector<Pose> queries;
  for (int attempts = 0; int(queries.size()) < count && attempts < 100 * count; ++attempts) {
    Eigen::Vector3d p = space.nodes[node(rng)] + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
    const double y = yaw(rng);
    if (fixed_height) p.z() = *fixed_height;
    if (surface.Distance(p) >= clearance) queries.push_back(Pose::FromPositionYawPitch(p, y));
  }
  std::vector<double> position(queries.size()), rotation(queries.size());
  tbb::parallel_for(std::size_t(0), queries.size(), [&](std::size_t i) {
    const Pose& snapped = SnapToDataset(dataset, queries[i], rotation_weight);
    position[i] = (snapped.position - queries[i].position).norm();
    rotation[i] = snapped.rotation.angularDistance(queries[i].rotation);
  });
  return SummariseSnapErrors(std::move(position), std::move(rotation));
}

}  // namespace scenic
