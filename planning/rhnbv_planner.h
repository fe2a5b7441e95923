// Receding-horizon next-best-view planning after Bircher et al., "Receding Horizon Next-Best-View
// Planner for 3D Exploration", ICRA 2016 (ethz-asl/nbvplanner), the most used open NBV planner,
// as a peer of the scenic planner. An RRT grows from the agent's pose in free space; each
// node's gain is the unmapped volume its camera would see (raycast/ray_march.h); a node's value
// is its parent's plus its gain discounted by exp(-lambda * distance from the root); the path is
// the branch to the best node, of which only the first edge is executed (the execution rule);
// the rest of that branch seeds the next tree.
//
// It is an exploration planner: it chooses its own goal (PlanRequest::goal is ignored) and
// reports the chosen end in PlanResult::path.back().
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "geometry/navigability.h"
#include "geometry/voxel_map.h"
#include "planning/planner.h"
#include "planning/state_space.h"
#include "raycast/ray_march.h"

namespace scenic {

struct RhnbvOptions {
  // The paper's experiments (nbvplanner's exploration.yaml): lambda 0.5, extension range 1 m,
  // 30 initial nodes, up to 200 while no gain is found, gain range 1.5 m, unmapped weight 1.
  double degressive_coeff = 0.5;   // lambda (1/m)
  double extension_range = 1.0;    // m: the longest tree edge
  int initial_iterations = 30;     // nodes added before the best branch is taken
  int cutoff_iterations = 200;     // nodes at most while the best value is still zero
  GainRays gain;                   // range 1.5 m
  PinholeCamera camera;            // the agent's camera (the gain's frustum)
  StateSpaceOptions state_space;
  NavigabilityOptions navigability;  // the tree's collision checks, as for every planner
  // nbvplanner grows its tree in known free space only (unobserved = obstacle). Off by default:
  // every planner here uses the same navigability, and after one stereo pair the known free space
  // (a cone of carved rays) leaves a body of 0.2 m no room to leave its start (measured: in the
  // quick experiment the tree never grew past its root and both agents stalled).
  bool known_free_space_only = false;
  std::vector<Pose> seed_branch;   // the previous best branch without its executed first edge
  std::uint64_t seed = 1;
  void Check() const;
};

// Thread safety: one Solve at a time; holds a reference to the map.
class RhnbvPlanner : public Planner {
 public:
  RhnbvPlanner(const VoxelMap& map, const RhnbvOptions& options);
  std::string name() const override { return "rhnbv"; }
  bool goal_directed() const override { return false; }
  // Grows the tree from request.start (request.max_iterations caps the sampling attempts,
  // request.time_budget the time). kReachedGoal: a branch with gain was found; kPartial: the
  // cutoff came without gain (the map around the agent is explored) and the path is the start
  // alone; kInvalidStart: the start is not in known free space.
  PlanResult Solve(const PlanRequest& request) override;
  void Clear() override;

  struct Node {
    Pose pose;
    int parent = -1;
    double distance = 0;  // along the tree from the root (m)
    double gain = 0;      // m^3
    double value = 0;     // sum over the branch of gain * exp(-lambda * distance)
  };
  const std::vector<Node>& tree() const { return nodes_; }

 private:
  int Add(const Pose& pose, int parent);
  Pose Sample(const Pose& root);

  const VoxelMap& map_;
  RhnbvOptions options_;
  Navigability navigability_;
  DenseStateGrid grid_;
  std::mt19937_64 rng_;
  std::vector<Node> nodes_;
  double sample_radius_ = 10;
};

}  // namespace scenic
