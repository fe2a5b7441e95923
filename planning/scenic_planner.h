// The scenic pathplanner (section 3.3.1, Algorithm 1): an RRT*-style tree from the current pose to
// the NBV whose random samples come from the SMC particle set, with the stereo-pair cost of
// eq. 9 on the nodes and eq. 10 on the edges. Written here rather than on OMPL's RRT*: that one
// assumes symmetric motion costs (OMPL issue 138), and the SfM node cost depends on the parent.
#pragma once

#include <functional>
#include <random>
#include <vector>

#include "geometry/navigability.h"
#include "geometry/voxel_map.h"
#include "planning/planner.h"
#include "planning/state_space.h"
#include "planning/stereo_cost.h"
#include "planning/execution.h"

namespace scenic {

enum class TreeMode {
  kSfm,            // a node's cost is C(parent, node): successive views form good stereo pairs
  kCollaborative,  // a node's cost is C(node, other agent's last known pose)
};

struct ScenicPlannerOptions {
  TreeMode mode = TreeMode::kSfm;
  Pose other_agent;              // kCollaborative: the other agent's last known pose
  double step = ExecutionRule{}.step;                      // Delta_q: the largest position step of an extension (m)
  double max_angle_step = ExecutionRule{}.max_angle_step;  // the largest rotation of an extension (rad)
  double rotation_weight = 0.2;  // metres per radian in PoseDistance (eq. 10's |q_new - q_near|)
  double goal_bias = 0.1;        // probability of sampling the goal instead of the particle set
  double rewire_factor = 1.0;    // gamma of the shrinking rewire radius (below)
  StateSpaceOptions state_space;
  StereoCostOptions stereo;
  NavigabilityOptions navigability;
  std::uint64_t seed = 1;
  void Check() const;  // throws std::invalid_argument naming the field
};

// Eq. 10: C_edge = (C_new + C_near) / 2 * |q_new - q_near|.
double EdgeCost(double node_cost_new, double node_cost_near, double distance);

// Draws a pose from the NBV cost space (SAMPLENBVCOSTSPACE): usually SmcGoalEstimator::SampleForPlanner.
using PoseSampler = std::function<Pose(std::mt19937_64*)>;

// The tree: nearest and near vertices by linear scan (trees of a few thousand nodes); the rewire
// radius shrinks as r = clamp(gamma * D * (ln n / n)^(1/4), Delta_q, 3 Delta_q) with D the diagonal
// of the map's known bounds. Holds references to the map and the sampler: they must outlive it.
class ScenicPlanner : public Planner {
 public:
  ScenicPlanner(const VoxelMap& map, PoseSampler sampler, const ScenicPlannerOptions& options = {});
  std::string name() const override { return options_.mode == TreeMode::kSfm ? "scenic-sfm" : "scenic-collaborative"; }
  PlanResult Solve(const PlanRequest& request) override;
  void Clear() override;

  struct Node {
    Pose pose;
    int parent = -1;
    double node_cost = 0;     // eq. 9 for this node (SfM: with its parent; collaborative: with the other agent)
    double cost_to_come = 0;  // sum of eq. 10 edge costs from the root
  };
  const std::vector<Node>& tree() const { return nodes_; }

 private:
  double NodeCost(const Pose& pose, int parent) const;
  Pose Steer(const Pose& from, const Pose& to) const;
  void PropagateCosts(int node);
  int Nearest(const Pose& sample) const;
  // Adds `candidate` under the cheapest parent within the rewire radius, then rewires; its index.
  int Insert(const Pose& candidate, int nearest, double diagonal);
  void Rewire(int added, int parent, const std::vector<int>& near);
  void ExtractPath(int goal_node, const Pose& goal, PlanResult* result) const;

  const VoxelMap& map_;
  PoseSampler sampler_;
  ScenicPlannerOptions options_;
  Navigability navigability_;
  std::mt19937_64 rng_;
  std::vector<Node> nodes_;
  std::vector<std::vector<int>> children_;
};

}  // namespace scenic
