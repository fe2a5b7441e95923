#include "planning/rhnbv_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "geometry/option_check.h"

namespace scenic {
namespace {

NavigabilityOptions TreeSpace(const RhnbvOptions& options) {
  NavigabilityOptions n = options.navigability;
  if (options.known_free_space_only) n.unobserved_is_obstacle = true;
  return n;
}

}  // namespace

void RhnbvOptions::Check() const {
  const OptionCheckFailure fail("RhnbvOptions");
  if (!(degressive_coeff >= 0 && degressive_coeff < 100)) fail("degressive_coeff", degressive_coeff, "must be in [0, 100)");
  if (!(extension_range > 0 && extension_range < 100)) fail("extension_range", extension_range, "must be in (0, 100) m");
  if (initial_iterations < 1) fail("initial_iterations", initial_iterations, "must be >= 1");
  if (cutoff_iterations < initial_iterations) fail("cutoff_iterations", cutoff_iterations, "must be >= initial_iterations");
  gain.Check();
  camera.Check();
  state_space.Check();
  navigability.Check();
}

RhnbvPlanner::RhnbvPlanner(const VoxelMap& map, const RhnbvOptions& options)
    : map_(map), options_(options), navigability_(map, TreeSpace(options)), grid_(map),
      rng_(options.seed) {
  options_.Check();
  // nbvplanner samples in a sphere around the root whose radius is the exploration box's diagonal.
  if (const auto bounds = map.KnownBounds()) sample_radius_ = std::max(1.0, (bounds->max - bounds->min).norm());
}

void RhnbvPlanner::Clear() { nodes_.clear(); }

int RhnbvPlanner::Add(const Pose& pose, int parent) {
  Node node;
  node.pose = pose;
  node.parent = parent;
  if (parent >= 0) {
    const Node& p = nodes_[std::size_t(parent)];
    node.distance = p.distance + (pose.position - p.pose.position).norm();
    node.gain = UnobservedGain(grid_, pose, options_.camera, options_.gain);
    node.value = p.value + node.gain * std::exp(-options_.degressive_coeff * node.distance);
  }
  nodes_.push_back(node);
  return int(nodes_.size()) - 1;
}

// A uniform direction and distance within the sampling sphere, steered to the extension range
// from the nearest node by the caller; a random orientation of the state space.
Pose RhnbvPlanner::Sample(const Pose& root) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d offset;
  do offset = Eigen::Vector3d(u(rng_), u(rng_), u(rng_));
  while (offset.squaredNorm() > 1.0);
  return RandomPose(options_.state_space, root.position + sample_radius_ * offset, &rng_);
}

PlanResult RhnbvPlanner::Solve(const PlanRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  PlanResult result;
  Clear();
  if (!request.start.IsFinite() || !navigability_.IsPositionFree(request.start.position)) {
    result.status = PlanResult::Status::kInvalidStart;
    return result;
  }
  Add(request.start, -1);
  int best = 0;
  // The remainder of the previous best branch, re-scored on the current map, as far as it is free.
  for (const Pose& p : options_.seed_branch) {
    if (!p.IsFinite() || !navigability_.IsMotionFree(nodes_.back().pose.position, p.position)) break;
    const int added = Add(p, int(nodes_.size()) - 1);
    if (nodes_[std::size_t(added)].value > nodes_[std::size_t(best)].value) best = added;
  }
  int iteration = 0;
  for (; iteration < request.max_iterations && elapsed() < request.time_budget; ++iteration) {
    const int grown = int(nodes_.size()) - 1;
    if (grown >= options_.initial_iterations && nodes_[std::size_t(best)].value > 0) break;
    if (grown >= options_.cutoff_iterations) break;
    Pose sample = Sample(request.start);
    int nearest = 0;
    for (std::size_t i = 1; i < nodes_.size(); ++i)
      if ((nodes_[i].pose.position - sample.position).squaredNorm() <
          (nodes_[std::size_t(nearest)].pose.position - sample.position).squaredNorm())
        nearest = int(i);
    const Eigen::Vector3d from = nodes_[std::size_t(nearest)].pose.position;
    const Eigen::Vector3d direction = sample.position - from;
    if (direction.norm() > options_.extension_range) sample.position = from + direction.normalized() * options_.extension_range;
    if (options_.state_space.space == StateSpace::kSe2) sample.position.z() = options_.state_space.se2_height;
    if (!navigability_.IsMotionFree(from, sample.position)) continue;
    const int added = Add(sample, nearest);
    if (nodes_[std::size_t(added)].value > nodes_[std::size_t(best)].value) best = added;
  }
  result.iterations = iteration;
  result.status = nodes_[std::size_t(best)].value > 0 ? PlanResult::Status::kReachedGoal : PlanResult::Status::kPartial;
  for (int v = best; v >= 0; v = nodes_[std::size_t(v)].parent) result.path.push_back(nodes_[std::size_t(v)].pose);
  std::reverse(result.path.begin(), result.path.end());
  result.cost = -nodes_[std::size_t(best)].value;  // a planner's cost: lower is better
  result.length = PathLength(result.path);
  result.seconds = elapsed();
  return result;
}

}  // namespace scenic
