#include "planning/scenic_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "geometry/option_check.h"

namespace scenic {

double EdgeCost(double node_cost_new, double node_cost_near, double distance) {
  return 0.5 * (node_cost_new + node_cost_near) * distance;  // eq. 10
}

void ScenicPlannerOptions::Check() const {
  const OptionCheckFailure fail("ScenicPlannerOptions");
  if (!(step > 0) || !std::isfinite(step)) fail("step", step, "must be finite and positive");
  if (!(max_angle_step > 0) || !std::isfinite(max_angle_step)) fail("max_angle_step", max_angle_step, "must be finite and positive");
  if (!(rotation_weight >= 0) || !std::isfinite(rotation_weight)) fail("rotation_weight", rotation_weight, "must be finite and >= 0");
  if (!(goal_bias >= 0 && goal_bias <= 1)) fail("goal_bias", goal_bias, "must be in [0, 1]");
  if (!(rewire_factor >= 0) || !std::isfinite(rewire_factor)) fail("rewire_factor", rewire_factor, "must be finite and >= 0");
  if (mode == TreeMode::kCollaborative && !other_agent.IsFinite())
    throw std::invalid_argument("ScenicPlannerOptions.other_agent must be a finite pose in collaborative mode");
  state_space.Check();
  stereo.Check();
  navigability.Check();
}

ScenicPlanner::ScenicPlanner(const VoxelMap& map, PoseSampler sampler, const ScenicPlannerOptions& options)
    : map_(map), sampler_(std::move(sampler)), options_(options), navigability_(map, options.navigability),
      rng_(options.seed) {
  options_.Check();
  if (!sampler_) throw std::invalid_argument("ScenicPlanner: no sampler");
}

void ScenicPlanner::Clear() {
  nodes_.clear();
  children_.clear();
  rng_.seed(options_.seed);
}

double ScenicPlanner::NodeCost(const Pose& pose, int parent) const {
  if (options_.mode == TreeMode::kCollaborative) return StereoPairCost(pose, options_.other_agent, map_, options_.stereo).total;
  if (parent < 0) return 0.0;  // the root has no predecessor view
  return StereoPairCost(nodes_[std::size_t(parent)].pose, pose, map_, options_.stereo).total;
}

Pose ScenicPlanner::Steer(const Pose& from, const Pose& to) const {
  const double distance = (to.position - from.position).norm();
  const double angle = from.rotation.angularDistance(to.rotation);
  double t = 1.0;
  if (distance > options_.step) t = std::min(t, options_.step / distance);
  if (angle > options_.max_angle_step) t = std::min(t, options_.max_angle_step / angle);
  return InterpolatePose(options_.state_space, from, to, t);
}

void ScenicPlanner::PropagateCosts(int node) {
  // After a rewire the node's cost (SfM: it has a new parent) and so the edges to its children
  // change: recompute the subtree depth first.
  std::vector<int> stack{node};
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    for (int child : children_[std::size_t(n)]) {
      Node& c = nodes_[std::size_t(child)];
      const Node& p = nodes_[std::size_t(n)];
      c.node_cost = NodeCost(c.pose, n);
      c.cost_to_come = p.cost_to_come + EdgeCost(c.node_cost, p.node_cost, PoseDistance(p.pose, c.pose, options_.rotation_weight));
      stack.push_back(child);
    }
  }
}

int ScenicPlanner::Nearest(const Pose& sample) const {
  int nearest = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const double d = PoseDistance(nodes_[i].pose, sample, options_.rotation_weight);
    if (d < best) {
      best = d;
      nearest = int(i);
    }
  }
  return nearest;
}

int ScenicPlanner::Insert(const Pose& candidate, int nearest, double diagonal) {
  const double rw = options_.rotation_weight;
  // Choose the parent within the shrinking radius that gives the cheapest cost-to-come.
  const double n = double(nodes_.size()) + 1;
  const double radius = std::clamp(options_.rewire_factor * diagonal * std::pow(std::log(n) / n, 0.25),
                                   options_.step, 3 * options_.step);
  std::vector<int> near;
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (PoseDistance(nodes_[i].pose, candidate, rw) <= radius) near.push_back(int(i));
  int parent = nearest;
  double node_cost = NodeCost(candidate, nearest);
  double cost_to_come = nodes_[std::size_t(nearest)].cost_to_come +
                        EdgeCost(node_cost, nodes_[std::size_t(nearest)].node_cost,
                                 PoseDistance(nodes_[std::size_t(nearest)].pose, candidate, rw));
  for (int i : near) {
    if (i == nearest) continue;
    const Node& q = nodes_[std::size_t(i)];
    const double c = NodeCost(candidate, i);
    const double total = q.cost_to_come + EdgeCost(c, q.node_cost, PoseDistance(q.pose, candidate, rw));
    if (total < cost_to_come && navigability_.IsMotionFree(q.pose.position, candidate.position)) {
      parent = i;
      node_cost = c;
      cost_to_come = total;
    }
  }
  const int added = int(nodes_.size());
  nodes_.push_back(Node{candidate, parent, node_cost, cost_to_come});
  children_.emplace_back();
  children_[std::size_t(parent)].push_back(added);
  Rewire(added, parent, near);
  return added;
}

// A near node is re-parented under the new one if that makes it cheaper (eq. 10 along the edge).
void ScenicPlanner::Rewire(int added, int parent, const std::vector<int>& near) {
  const double rw = options_.rotation_weight;
  const Node fresh = nodes_[std::size_t(added)];
  for (int i : near) {
    if (i == parent || i == 0) continue;
    Node& q = nodes_[std::size_t(i)];
    const double c = NodeCost(q.pose, added);
    const double total = fresh.cost_to_come + EdgeCost(c, fresh.node_cost, PoseDistance(fresh.pose, q.pose, rw));
    if (total < q.cost_to_come && navigability_.IsMotionFree(fresh.pose.position, q.pose.position)) {
      auto& siblings = children_[std::size_t(q.parent)];
      siblings.erase(std::find(siblings.begin(), siblings.end(), i));
      q.parent = added;
      q.node_cost = c;
      q.cost_to_come = total;
      children_[std::size_t(added)].push_back(i);
      PropagateCosts(i);
    }
  }
}

// The path to `goal_node`, or when the budget ran out (-1), the best partial path: to the node
// nearest the goal.
void ScenicPlanner::ExtractPath(int goal_node, const Pose& goal, PlanResult* result) const {
  int end = goal_node;
  if (end < 0) {
    end = Nearest(goal);
    result->status = nodes_.size() > 1 ? PlanResult::Status::kPartial : PlanResult::Status::kNoPath;
  } else {
    result->status = PlanResult::Status::kReachedGoal;
  }
  for (int v = end; v >= 0; v = nodes_[std::size_t(v)].parent) result->path.push_back(nodes_[std::size_t(v)].pose);
  std::reverse(result->path.begin(), result->path.end());
  result->cost = nodes_[std::size_t(end)].cost_to_come;
  result->length = PathLength(result->path);
}

PlanResult ScenicPlanner::Solve(const PlanRequest& request) {
  const auto start_time = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count(); };
  PlanResult result;
  Clear();
  if (!request.start.IsFinite() || !navigability_.IsPositionFree(request.start.position)) {
    result.status = PlanResult::Status::kInvalidStart;
    return result;
  }
  if (!request.goal.IsFinite() || !navigability_.IsPositionFree(request.goal.position)) {
    result.status = PlanResult::Status::kInvalidGoal;
    return result;
  }
  nodes_.push_back(Node{request.start, -1, NodeCost(request.start, -1), 0.0});
  children_.emplace_back();
  double diagonal = 10.0;
  if (const auto bounds = map_.KnownBounds()) diagonal = (bounds->max - bounds->min).norm();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int goal_node = -1;
  int iteration = 0;
  for (; iteration < request.max_iterations && elapsed() < request.time_budget; ++iteration) {
    const Pose sample = unit(rng_) < options_.goal_bias ? request.goal : sampler_(&rng_);
    const int nearest = Nearest(sample);
    const Pose candidate = Steer(nodes_[std::size_t(nearest)].pose, sample);
    if (!navigability_.IsMotionFree(nodes_[std::size_t(nearest)].pose.position, candidate.position)) continue;
    const int added = Insert(candidate, nearest, diagonal);
    if (PoseDistance(candidate, request.goal, options_.rotation_weight) <= request.goal_tolerance) {
      goal_node = added;
      ++iteration;
      break;
    }
  }
  result.iterations = iteration;
  ExtractPath(goal_node, request.goal, &result);
  result.seconds = elapsed();
  return result;
}

}  // namespace scenic
