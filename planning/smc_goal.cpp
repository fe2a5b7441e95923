#include "planning/smc_goal.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_set>

#include "geometry/option_check.h"

namespace scenic {

const char* ToString(SmcIterationReport::Status status) {
  switch (status) {
    case SmcIterationReport::Status::kOk: return "ok";
    case SmcIterationReport::Status::kAgentOutsideMap: return "agent_outside_map";
    case SmcIterationReport::Status::kAgentBlocked: return "agent_blocked";
    case SmcIterationReport::Status::kNoReachableSpace: return "no_reachable_space";
  }
  return "?";
}

void SmcOptions::Check() const {
  const OptionCheckFailure fail("SmcOptions");
  if (particles < 1 || particles > 10000000) fail("particles", particles, "must be in [1, 1e7]");
  if (!(keep_best_fraction >= 0 && keep_best_fraction <= 1)) fail("keep_best_fraction", keep_best_fraction, "must be in [0, 1]");
  if (!(resample_fraction >= 0 && resample_fraction <= 1)) fail("resample_fraction", resample_fraction, "must be in [0, 1]");
  if (keep_best_fraction + resample_fraction > 1 + 1e-12)
    fail("keep_best_fraction + resample_fraction", keep_best_fraction + resample_fraction, "must be <= 1");
  if (!(position_sigma >= 0) || !std::isfinite(position_sigma)) fail("position_sigma", position_sigma, "must be finite and >= 0");
  if (!(yaw_sigma >= 0) || !std::isfinite(yaw_sigma)) fail("yaw_sigma", yaw_sigma, "must be finite and >= 0");
  if (!(pitch_sigma >= 0) || !std::isfinite(pitch_sigma)) fail("pitch_sigma", pitch_sigma, "must be finite and >= 0");
  if (max_redraws < 0) fail("max_redraws", max_redraws, "must be >= 0");
  if (!(planner_jitter_position >= 0)) fail("planner_jitter_position", planner_jitter_position, "must be >= 0");
  if (!(planner_jitter_yaw >= 0)) fail("planner_jitter_yaw", planner_jitter_yaw, "must be >= 0");
  if (nearest_tie && random_tie) fail("random_tie", "on", "must be off when nearest_tie is on (one rule for ties)");
  state_space.Check();
  navigability.Check();
}

SmcGoalEstimator::SmcGoalEstimator(const SmcOptions& options)
    : options_(options), rng_(options.seed), tie_rng_(options.seed ^ 0x7469655f72756c65ULL) {  // "tie_rule"
  options_.Check();
}

bool SmcGoalEstimator::Reachable(const Eigen::Vector3d& position) const {
  if (resolution_ <= 0) return false;
  const std::optional<VoxelKey> key = KeyAtResolution(resolution_, position);
  return key && reachable_.Contains(*key);
}

Eigen::Vector3d SmcGoalEstimator::KeyCentre(const VoxelKey& key) const { return CentreAtResolution(resolution_, key); }

bool SmcGoalEstimator::Valid(const Pose& pose) const { return Reachable(pose.position); }

Pose SmcGoalEstimator::UniformPose() {
  const std::vector<std::uint64_t>& eligible = SampleVoxels();
  std::uniform_int_distribution<std::size_t> pick(0, eligible.size() - 1);
  std::uniform_real_distribution<double> offset(-0.5, 0.5);
  Eigen::Vector3d position = KeyCentre(UnpackKey(eligible[pick(rng_)]));
  for (int a = 0; a < 3; ++a) position(a) += 0.999 * resolution_ * offset(rng_);  // stay inside the voxel
  return RandomPose(options_.state_space, position, &rng_);
}

void SmcGoalEstimator::Score(const ViewCostEvaluator& evaluator, const std::vector<std::size_t>& indices,
                             SmcIterationReport* report) {
  if (indices.empty()) return;
  std::vector<Pose> poses;
  poses.reserve(indices.size());
  for (std::size_t i : indices) poses.push_back(particles_[i].pose);
  const std::vector<double> costs = evaluator.Evaluate(poses);
  for (std::size_t j = 0; j < indices.size(); ++j) particles_[indices[j]].cost = costs[j];
  report->rays_cast += indices.size() * evaluator.rays_per_view();
}

bool SmcGoalEstimator::Excluded(const Pose& pose) const {
  return std::any_of(excluded_.begin(), excluded_.end(), [&](const ExcludedView& e) {
    return WithinView(pose, e.view, e.position_tolerance, e.angle_tolerance);
  });
}

void SmcGoalEstimator::ExcludeFromGoal(const Pose& view, double position_tolerance, double angle_tolerance) {
  if (!view.IsFinite() || !(position_tolerance >= 0) || !(angle_tolerance >= 0))
    throw std::invalid_argument("ExcludeFromGoal: the view must be finite and the tolerances >= 0");
  excluded_.push_back({view, position_tolerance, angle_tolerance});
  if (!particles_.empty()) UpdateWeightsAndGoal();
}

bool SmcGoalEstimator::BetterGoal(const Particle& a, const Particle& b) const {
  if (a.weight != b.weight || !options_.nearest_tie) return a.weight > b.weight;
  return (a.pose.position - agent_position_).squaredNorm() < (b.pose.position - agent_position_).squaredNorm();
}

// SmcOptions::random_tie: of the particles that tie with `best` (the eligible ones only, when
// some are eligible), the last goal if it is one of them, else one drawn uniformly.
std::size_t SmcGoalEstimator::TiedGoal(std::size_t best, bool among_eligible) {
  const double weight = particles_[best].weight;
  const auto tied = [&](std::size_t i) {
    return particles_[i].weight == weight && (!among_eligible || !Excluded(particles_[i].pose));
  };
  if (goal_index_ && *goal_index_ < particles_.size() && tied(*goal_index_)) return *goal_index_;
  std::vector<std::size_t> ties;
  for (std::size_t i = 0; i < particles_.size(); ++i)
    if (tied(i)) ties.push_back(i);
  return ties[std::uniform_int_distribution<std::size_t>(0, ties.size() - 1)(tie_rng_)];
}

void SmcGoalEstimator::UpdateWeightsAndGoal() {
  for (Particle& p : particles_) p.weight = ParticleWeight(p.cost);  // eq. 1
  std::size_t best = 0;
  std::optional<std::size_t> best_eligible;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    if (BetterGoal(particles_[i], particles_[best])) best = i;
    if (!excluded_.empty() && (!best_eligible || BetterGoal(particles_[i], particles_[*best_eligible])) &&
        !Excluded(particles_[i].pose))
      best_eligible = i;
  }
  if (best_eligible) best = *best_eligible;
  if (options_.random_tie && !particles_.empty()) best = TiedGoal(best, best_eligible.has_value());
  goal_index_ = particles_.empty() ? std::nullopt : std::optional<std::size_t>(best);
  goal_ = particles_.empty() ? std::nullopt : std::optional<Particle>(particles_[best]);
  // Report the goal at its voxel's centre: reachability certifies voxel centres (clearance from
  // every obstacle), while a particle anywhere inside its voxel may lie up to half a voxel diagonal
  // closer to an obstacle, and a planner would then refuse it as an invalid goal.
  if (goal_) {
    if (const std::optional<VoxelKey> key = KeyAtResolution(resolution_, goal_->pose.position)) goal_->pose.position = KeyCentre(*key);
  }
}

std::vector<std::size_t> SmcGoalEstimator::AffectedParticles(const VoxelMap& map, const ViewCostEvaluator& evaluator,
                                                              const IntegrationReport& changes) const {
  // Changed voxels grouped into blocks of 8^3 voxels; each block is tested as its bounding sphere
  // against each particle's view frustum, conservatively (a sphere touching the frustum planes
  // counts), so no particle whose rays could see a change is missed.
  std::unordered_set<std::uint64_t> blocks;
  auto add = [&](const VoxelKey& k) {
    blocks.insert(PackKey(VoxelKey(std::uint16_t(k[0] >> 3), std::uint16_t(k[1] >> 3), std::uint16_t(k[2] >> 3))));
  };
  for (const VoxelChange& c : changes.state_changes) add(c.key);
  for (const VoxelKey& k : changes.points_changed) add(k);
  for (const VoxelKey& k : changes.frontier_added) add(k);
  for (const VoxelKey& k : changes.frontier_removed) add(k);
  std::vector<Eigen::Vector3d> centres;
  std::vector<std::uint64_t> sorted(blocks.begin(), blocks.end());
  std::sort(sorted.begin(), sorted.end());
  const double block = 8 * map.resolution();
  for (std::uint64_t b : sorted) {
    const VoxelKey k = UnpackKey(b);
    // Block b covers keys [8 k, 8 k + 8): its centre is the mean of its first and last voxel.
    const VoxelKey first(std::uint16_t(k[0] << 3), std::uint16_t(k[1] << 3), std::uint16_t(k[2] << 3));
    centres.push_back(map.CentreOf(first) + Eigen::Vector3d::Constant(3.5 * map.resolution()));
  }
  const double radius = block * std::sqrt(3.0) / 2.0;
  const PinholeCamera& camera = evaluator.camera();
  const double x_min = (-0.5 - camera.cx) / camera.fx, x_max = (camera.width - 0.5 - camera.cx) / camera.fx;
  const double y_min = (-0.5 - camera.cy) / camera.fy, y_max = (camera.height - 0.5 - camera.cy) / camera.fy;
  const double nx_min = std::sqrt(1 + x_min * x_min), nx_max = std::sqrt(1 + x_max * x_max);
  const double ny_min = std::sqrt(1 + y_min * y_min), ny_max = std::sqrt(1 + y_max * y_max);
  std::vector<std::size_t> affected;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    const Pose& pose = particles_[i].pose;
    const Eigen::Matrix3d to_camera = pose.rotation.conjugate().toRotationMatrix();
    for (const Eigen::Vector3d& c : centres) {
      const Eigen::Vector3d p = to_camera * (c - pose.position);
      if (p.z() < camera.near - radius || p.z() > camera.far + radius) continue;
      // Signed distances to the four side planes (positive outside).
      if ((p.x() - x_max * p.z()) / nx_max > radius) continue;
      if ((x_min * p.z() - p.x()) / nx_min > radius) continue;
      if ((p.y() - y_max * p.z()) / ny_max > radius) continue;
      if ((y_min * p.z() - p.y()) / ny_min > radius) continue;
      affected.push_back(i);
      break;
    }
  }
  return affected;
}

// Step 1 of Iterate: the reachable voxels from the agent, and those eligible for sampling.
// Returns false (with the report's status set, nothing changed) when there are none.
bool SmcGoalEstimator::UpdateReachable(const VoxelMap& map, const Eigen::Vector3d& agent_position,
                                       const SharedFreeGrid* free_grid, SmcIterationReport* report) {
  const Navigability navigability(map, options_.navigability);
  Navigability::Reachable reachable = free_grid ? navigability.ReachableFrom(free_grid->Get(), agent_position)
                                                : navigability.ReachableFrom(agent_position);
  if (reachable.status != Navigability::ReachStatus::kOk) {
    report->status = reachable.status == Navigability::ReachStatus::kStartBlocked
                         ? SmcIterationReport::Status::kAgentBlocked
                         : SmcIterationReport::Status::kAgentOutsideMap;
    return false;
  }
  // In SE(2) only the layer at the agents' height; otherwise every reachable voxel (not copied).
  std::vector<std::uint64_t> layer_voxels;
  const bool se2 = options_.state_space.space == StateSpace::kSe2;
  if (se2) {
    const std::optional<VoxelKey> layer = map.KeyOf({0, 0, options_.state_space.se2_height});
    for (std::uint64_t k : reachable.voxels)
      if (layer && UnpackKey(k)[2] == (*layer)[2]) layer_voxels.push_back(k);
  }
  if ((se2 ? layer_voxels : reachable.voxels).empty()) {
    report->status = SmcIterationReport::Status::kNoReachableSpace;
    return false;
  }
  reachable_ = std::move(reachable);
  se2_layer_voxels_ = std::move(layer_voxels);
  resolution_ = map.resolution();
  return true;
}

// Step 2 of Iterate: the costs of the current set (all of them the first time; after a map change
// the particles it invalidated, redrawn, and those whose view it touched).
void SmcGoalEstimator::ScoreCurrentSet(const VoxelMap& map, const ViewCostEvaluator& evaluator, bool first,
                                       bool map_changed, const IntegrationReport* changes, SmcIterationReport* report) {
  const std::size_t n = std::size_t(options_.particles);
  if (first) {
    goal_index_.reset();  // a new set: no particle is the last goal
    particles_.assign(n, Particle{});
    for (Particle& p : particles_) p.pose = UniformPose();
    std::vector<std::size_t> all(n);
    std::iota(all.begin(), all.end(), 0);
    Score(evaluator, all, report);
    report->new_particles_scored = n;
    return;
  }
  if (!map_changed) {
    report->kept_scores = n;  // nothing to re-score: no saving to claim either
    return;
  }
  // Particles that the map change made invalid are replaced by fresh uniform ones.
  std::vector<std::size_t> rescore;
  std::vector<bool> marked(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (!Valid(particles_[i].pose)) {
      if (goal_index_ == i) goal_index_.reset();  // the last goal is gone, not the fresh particle
      particles_[i].pose = UniformPose();
      marked[i] = true;
      ++report->redrawn;
    }
  }
  if (changes != nullptr) {
    for (std::size_t i : AffectedParticles(map, evaluator, *changes)) marked[i] = true;
  } else {
    std::fill(marked.begin(), marked.end(), true);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (marked[i]) rescore.push_back(i);
  Score(evaluator, rescore, report);
  report->rescored_particles = rescore.size();
  report->kept_scores = n - rescore.size();
  report->rays_saved = report->kept_scores * evaluator.rays_per_view();
}

// Step 4 of Iterate: I_p best kept, I_q drawn by weight (systematic resampling) and moved by
// noise, I_u uniform; then the new particles are scored.
void SmcGoalEstimator::Resample(const ViewCostEvaluator& evaluator, SmcIterationReport* report) {
  const std::size_t n = std::size_t(options_.particles);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return particles_[a].weight > particles_[b].weight; });
  if (options_.random_tie && goal_index_) {  // the goal is kept, first in I_p (n_p may be 0: then it is not)
    const auto at = std::find(order.begin(), order.end(), *goal_index_);
    if (at != order.end()) std::rotate(order.begin(), at, at + 1);
  }
  const auto n_p = std::size_t(std::llround(options_.keep_best_fraction * double(n)));
  const auto n_q = std::min(n - n_p, std::size_t(std::llround(options_.resample_fraction * double(n))));
  const std::size_t n_u = n - n_p - n_q;
  std::vector<Particle> next;
  next.reserve(n);
  for (std::size_t i = 0; i < n_p; ++i) next.push_back(particles_[order[i]]);
  // Systematic resampling over the normalised weights (uniform if every weight is 0).
  double total = 0;
  for (const Particle& p : particles_) total += std::max(0.0, p.weight);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double start = unit(rng_);
  double cumulative = 0;
  std::size_t j = 0;
  for (std::size_t k = 0; k < n_q; ++k) {
    const double target = (double(k) + start) / double(n_q);
    std::size_t chosen;
    if (total <= 0) {
      chosen = std::min(n - 1, std::size_t(target * double(n)));
    } else {
      while (j < n && cumulative + std::max(0.0, particles_[j].weight) / total < target) {
        cumulative += std::max(0.0, particles_[j].weight) / total;
        ++j;
      }
      chosen = std::min(j, n - 1);
    }
    next.push_back(Particle{NoisyCopy(particles_[chosen].pose, report), 0, 0});
  }
  for (std::size_t k = 0; k < n_u; ++k) next.push_back(Particle{UniformPose(), 0, 0});
  particles_.swap(next);
  if (goal_index_) goal_index_ = options_.random_tie && n_p > 0 ? std::optional<std::size_t>(0) : std::nullopt;
  std::vector<std::size_t> fresh(n - n_p);
  std::iota(fresh.begin(), fresh.end(), n_p);
  Score(evaluator, fresh, report);
  report->new_particles_scored += fresh.size();
  report->kept_best = n_p;
  report->resampled = n_q;
  report->uniform = n_u;
}

// A particle of I_q: the pose moved by gaussian noise, redrawn while it leaves reachable space,
// then a uniform pose instead.
Pose SmcGoalEstimator::NoisyCopy(const Pose& pose, SmcIterationReport* report) {
  for (int attempt = 0; attempt <= options_.max_redraws; ++attempt) {
    const Pose moved = PerturbPose(options_.state_space, pose, options_.position_sigma, options_.yaw_sigma,
                                   options_.pitch_sigma, &rng_);
    if (Valid(moved)) return moved;
    ++report->redrawn;
  }
  return UniformPose();
}

SmcIterationReport SmcGoalEstimator::Iterate(const VoxelMap& map, const ViewCostEvaluator& evaluator,
                                             const Eigen::Vector3d& agent_position, bool map_changed,
                                             const IntegrationReport* changes, const SharedFreeGrid* free_grid) {
  SmcIterationReport report;
  const bool first = particles_.empty() || resolution_ != map.resolution();
  // Reachable space depends only on voxel states: a change of points alone keeps it.
  const bool states_changed = map_changed && (changes == nullptr || !changes->state_changes.empty());
  if ((first || states_changed) && !UpdateReachable(map, agent_position, free_grid, &report)) return report;  // nothing changed
  report.reachable_voxels = reachable_.voxels.size();
  agent_position_ = agent_position;
  ScoreCurrentSet(map, evaluator, first, map_changed, changes, &report);
  UpdateWeightsAndGoal();  // 3. weights (eq. 1) and the goal
  Resample(evaluator, &report);
  UpdateWeightsAndGoal();
  MeasureSpread(&report);
  return report;
}

// The spread of the set (it must not collapse: the planner samples from all of it).
void SmcGoalEstimator::MeasureSpread(SmcIterationReport* report) const {
  const std::size_t n = particles_.size();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Particle& p : particles_) mean += p.pose.position;
  mean /= double(n);
  double squares = 0;
  std::size_t near_goal = 0;
  for (const Particle& p : particles_) {
    squares += (p.pose.position - mean).squaredNorm();
    if ((p.pose.position - goal_->pose.position).norm() < 0.5) ++near_goal;
  }
  report->spread = std::sqrt(squares / double(n));
  report->fraction_near_goal = double(near_goal) / double(n);
}

Pose SmcGoalEstimator::SampleForPlanner(std::mt19937_64* rng) const {
  if (particles_.empty()) throw std::logic_error("SampleForPlanner: no particles (call Iterate first)");
  std::vector<double> weights;
  weights.reserve(particles_.size());
  double total = 0;
  for (const Particle& p : particles_) {
    weights.push_back(std::max(0.0, p.weight));
    total += weights.back();
  }
  if (total <= 0) std::fill(weights.begin(), weights.end(), 1.0);
  std::discrete_distribution<std::size_t> pick(weights.begin(), weights.end());
  const Pose& base = particles_[pick(*rng)].pose;
  const Pose jittered = PerturbPose(options_.state_space, base, options_.planner_jitter_position,
                                    options_.planner_jitter_yaw, options_.planner_jitter_yaw, rng);
  return Valid(jittered) ? jittered : base;
}

}  // namespace scenic
