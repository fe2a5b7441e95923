#include "planning/ompl_planners.h"

#include <chrono>
#include <limits>
#include <mutex>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/Planner.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/base/spaces/SE3StateSpace.h>
#include <ompl/base/spaces/SO2StateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/base/spaces/SO3StateSpace.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "geometry/option_check.h"

namespace scenic {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

// Conversions between OMPL states and poses for the three spaces.
struct Conversions {
  StateSpaceOptions options;
  Pose ToPose(const ob::State* state) const {
    if (options.space == StateSpace::kSe2) {
      const auto* s = state->as<ob::SE2StateSpace::StateType>();
      return Pose::FromPositionYawPitch({s->getX(), s->getY(), options.se2_height}, s->getYaw());
    }
    if (options.space == StateSpace::kYaw) {
      const auto* s = state->as<ob::CompoundState>();
      const auto* p = s->as<ob::RealVectorStateSpace::StateType>(0);
      const auto* yaw = s->as<ob::SO2StateSpace::StateType>(1);
      return Pose::FromPositionYawPitch({p->values[0], p->values[1], p->values[2]}, yaw->value);
    }
    const auto* s = state->as<ob::SE3StateSpace::StateType>();
    const auto& r = s->rotation();
    Pose raw;
    raw.rotation = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized();
    raw.position = {s->getX(), s->getY(), s->getZ()};
    // Re-project onto roll 0 and the pitch range, as the scenic planner's poses.
    return Pose::FromPositionYawPitch(raw.position, raw.Yaw(), std::clamp(raw.Pitch(), -options.max_pitch, options.max_pitch));
  }
  void FromPose(const Pose& pose, ob::State* state) const {
    if (options.space == StateSpace::kSe2) {
      auto* s = state->as<ob::SE2StateSpace::StateType>();
      s->setXY(pose.position.x(), pose.position.y());
      s->setYaw(pose.Yaw());
      return;
    }
    if (options.space == StateSpace::kYaw) {
      auto* s = state->as<ob::CompoundState>();
      auto* p = s->as<ob::RealVectorStateSpace::StateType>(0);
      for (int a = 0; a < 3; ++a) p->values[a] = pose.position(a);
      s->as<ob::SO2StateSpace::StateType>(1)->value = pose.Yaw();
      return;
    }
    auto* s = state->as<ob::SE3StateSpace::StateType>();
    s->setXYZ(pose.position.x(), pose.position.y(), pose.position.z());
    s->rotation().w = pose.rotation.w();
    s->rotation().x = pose.rotation.x();
    s->rotation().y = pose.rotation.y();
    s->rotation().z = pose.rotation.z();
  }
};

class NavigabilityValidityChecker : public ob::StateValidityChecker {
 public:
  NavigabilityValidityChecker(const ob::SpaceInformationPtr& si, const Navigability& navigability, Conversions conversions)
      : ob::StateValidityChecker(si), navigability_(navigability), conversions_(conversions) {}
  bool isValid(const ob::State* state) const override {
    return si_->satisfiesBounds(state) && navigability_.IsPositionFree(conversions_.ToPose(state).position);
  }

 private:
  const Navigability& navigability_;
  Conversions conversions_;
};

// Straight motions checked exactly as the scenic planner checks them (Navigability::IsMotionFree).
class NavigabilityMotionValidator : public ob::MotionValidator {
 public:
  NavigabilityMotionValidator(const ob::SpaceInformationPtr& si, const Navigability& navigability, Conversions conversions)
      : ob::MotionValidator(si), navigability_(navigability), conversions_(conversions) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    if (!si_->isValid(s2)) {
      ++invalid_;
      return false;
    }
    const bool ok = navigability_.IsMotionFree(conversions_.ToPose(s1).position, conversions_.ToPose(s2).position);
    (ok ? valid_ : invalid_)++;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2, std::pair<ob::State*, double>& last_valid) const override {
    // Walk the motion in small steps; report the last valid state.
    const int steps = std::max(2, int(std::ceil(si_->distance(s1, s2) / 0.025)));
    ob::State* probe = si_->allocState();
    ob::State* previous = si_->allocState();
    si_->copyState(previous, s1);
    double last = 0;
    bool ok = true;
    for (int i = 1; i <= steps; ++i) {
      const double t = double(i) / steps;
      si_->getStateSpace()->interpolate(s1, s2, t, probe);
      const bool step_ok = si_->isValid(probe) &&
                           navigability_.IsMotionFree(conversions_.ToPose(previous).position, conversions_.ToPose(probe).position);
      si_->copyState(previous, probe);
      if (!step_ok) {
        ok = false;
        break;
      }
      last = t;
    }
    if (!ok) {
      if (last_valid.first != nullptr) si_->getStateSpace()->interpolate(s1, s2, last, last_valid.first);
      last_valid.second = last;
    }
    si_->freeState(probe);
    si_->freeState(previous);
    (ok ? valid_ : invalid_)++;
    return ok;
  }

 private:
  const Navigability& navigability_;
  Conversions conversions_;
};

// OMPL draws each sampler's seed from one process-wide generator, so a planner's samples would
// depend on how many samplers the process made before it (the planners run before it, the other
// agent's). Every sampler of a planner is seeded from the planner's own seed and a counter instead.
template <class Sampler>
class SeededSampler : public Sampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed) : Sampler(space) { this->rng_.setLocalSeed(seed); }
};

template <class Sampler>
void SeedSamplers(const ob::StateSpacePtr& space, std::uint64_t seed, const std::shared_ptr<std::uint32_t>& counter) {
  space->setStateSamplerAllocator([seed, counter](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    const std::uint64_t mixed = (seed + 0x9E3779B97F4A7C15ull * ++*counter) * 0xBF58476D1CE4E5B9ull;
    return std::make_shared<SeededSampler<Sampler>>(s, std::uint_fast32_t(mixed >> 32) | 1u);
  });
}

// OMPL's PRM (its roadmap growth and expansion, connection strategy and A* query), driven by a
// fixed amount of work in the calling thread. OMPL's own solve alternates growRoadmap and
// expandRoadmap in 0.2 s time slices (2:1) while a second thread checks for a solution, so how far
// the roadmap has grown when a path is found depends on the machine's timing (five seed-1
// experiment runs gave 0.20-0.51 coverage). Here the same 2:1 alternation runs by termination
// checks (growRoadmap for 2 x kRound, expandRoadmap for kRound), with the query checked after each
// round, until the given condition (an iteration count) stops it.
class FixedWorkPrm : public og::PRM {
 public:
  FixedWorkPrm(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::PRM(si) { rng_.setLocalSeed(seed); }
  ob::PlannerStatus solve(const ob::PlannerTerminationCondition& ptc) override {
    checkValidity();
    auto* goal = dynamic_cast<ob::GoalSampleableRegion*>(pdef_->getGoal().get());
    if (goal == nullptr) return ob::PlannerStatus::UNRECOGNIZED_GOAL_TYPE;
    while (const ob::State* st = pis_.nextStart()) startM_.push_back(addMilestone(si_->cloneState(st)));
    if (startM_.empty()) return ob::PlannerStatus::INVALID_START;
    if (goalM_.empty())
      if (const ob::State* st = pis_.nextGoal(ptc)) goalM_.push_back(addMilestone(si_->cloneState(st)));
    if (goalM_.empty()) return ob::PlannerStatus::INVALID_GOAL;
    if (!sampler_) sampler_ = si_->allocValidStateSampler();
    if (!simpleSampler_) simpleSampler_ = si_->allocStateSampler();
    std::vector<ob::State*> work(5);  // random-bounce steps of an expansion: OMPL PRM.cpp's MAX_RANDOM_BOUNCE_STEPS
    si_->allocStates(work);
    constexpr unsigned kRound = 10;  // termination checks of one expansion round
    ob::PathPtr solution;
    for (bool grow = true; !maybeConstructSolution(startM_, goalM_, solution) && !ptc; grow = !grow) {
      ob::IterationTerminationCondition round(grow ? 2 * kRound : kRound);
      const ob::PlannerTerminationCondition both = ob::plannerOrTerminationCondition(ptc, round);
      if (grow)
        growRoadmap(both, work[0]);
      else if (boost::num_vertices(g_) > 0)
        expandRoadmap(both, work);
    }
    si_->freeStates(work);
    if (!solution) return ob::PlannerStatus::TIMEOUT;
    ob::PlannerSolution found(solution);
    found.setPlannerName(getName());
    pdef_->addSolutionPath(found);
    return ob::PlannerStatus::EXACT_SOLUTION;
  }
};

class SeededRrtStar : public og::RRTstar {
 public:
  SeededRrtStar(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::RRTstar(si) { rng_.setLocalSeed(seed); }
};

ob::RealVectorBounds BoundsOf(const AlignedBox& box, int dimensions) {
  const auto n = unsigned(dimensions);
  ob::RealVectorBounds bounds(n);
  for (int a = 0; a < dimensions; ++a) {
    bounds.setLow(unsigned(a), box.min(a));
    bounds.setHigh(unsigned(a), box.max(a));
  }
  return bounds;
}

}  // namespace

void OmplPlannerOptions::Check() const {
  const OptionCheckFailure fail("OmplPlannerOptions");
  if (!(range > 0) || !std::isfinite(range)) fail("range", range, "must be finite and positive");
  if (budget_rounds < 1 || budget_rounds > kMaxBudgetRounds)
    fail("budget_rounds", budget_rounds, ("must be in [1, " + std::to_string(kMaxBudgetRounds) + "]").c_str());
  if (!(rotation_weight >= 0) || !std::isfinite(rotation_weight)) fail("rotation_weight", rotation_weight, "must be finite and >= 0");
  state_space.Check();
  navigability.Check();
}

struct OmplPlanner::Impl {
  const VoxelMap& map;
  OmplPlannerOptions options;
  Navigability navigability;
  Conversions conversions;
  ob::SpaceInformationPtr si;
  ob::PlannerPtr planner;
  Impl(const VoxelMap& m, const OmplPlannerOptions& o)
      : map(m), options(o), navigability(m, o.navigability), conversions{o.state_space} {}

  void Build() {
    AlignedBox bounds{{-1, -1, -1}, {1, 1, 1}};
    if (const auto known = map.KnownBounds()) {
      // Two voxels of margin: an agent standing in the outermost known voxel sits on the bounds'
      // face, and float rounding of the octree's bounds can put it a hair outside (OMPL then
      // refuses the start: "invalid bounds"; seen in a -O2 build). Outside the known map nothing
      // is free anyway unless unobserved space is allowed.
      bounds = *known;
      const Eigen::Vector3d margin = Eigen::Vector3d::Constant(2 * map.resolution());
      bounds.min -= margin;
      bounds.max += margin;
    }
    ob::StateSpacePtr space;
    auto counter = std::make_shared<std::uint32_t>(0);
    if (options.state_space.space == StateSpace::kSe2) {
      auto se2 = std::make_shared<ob::SE2StateSpace>();
      se2->setBounds(BoundsOf(bounds, 2));
      SeedSamplers<ob::RealVectorStateSampler>(se2->getSubspace(0), options.seed, counter);
      SeedSamplers<ob::SO2StateSampler>(se2->getSubspace(1), options.seed, counter);
      space = se2;
    } else if (options.state_space.space == StateSpace::kYaw) {
      auto position = std::make_shared<ob::RealVectorStateSpace>(3);
      position->setBounds(BoundsOf(bounds, 3));
      auto yaw = std::make_shared<ob::SO2StateSpace>();
      SeedSamplers<ob::RealVectorStateSampler>(position, options.seed, counter);
      SeedSamplers<ob::SO2StateSampler>(yaw, options.seed, counter);
      auto compound = std::make_shared<ob::CompoundStateSpace>();
      compound->addSubspace(position, 1.0);
      compound->addSubspace(yaw, std::max(1e-9, options.rotation_weight));
      compound->lock();
      space = compound;
    } else {
      auto se3 = std::make_shared<ob::SE3StateSpace>();
      se3->setBounds(BoundsOf(bounds, 3));
      SeedSamplers<ob::RealVectorStateSampler>(se3->getSubspace(0), options.seed, counter);
      SeedSamplers<ob::SO3StateSampler>(se3->getSubspace(1), options.seed, counter);
      space = se3;
    }
    si = std::make_shared<ob::SpaceInformation>(space);
    si->setStateValidityChecker(std::make_shared<NavigabilityValidityChecker>(si, navigability, conversions));
    si->setMotionValidator(std::make_shared<NavigabilityMotionValidator>(si, navigability, conversions));
    si->setup();
    if (options.algorithm == OmplPlannerOptions::Algorithm::kRrtStar) {
      auto rrt = std::make_shared<SeededRrtStar>(si, std::uint_fast32_t(options.seed * 2654435761u + 1));
      rrt->setRange(options.range);
      planner = rrt;
    } else {
      planner = std::make_shared<FixedWorkPrm>(si, std::uint_fast32_t(options.seed * 2654435761u + 2));
    }
  }
};

OmplPlanner::OmplPlanner(const VoxelMap& map, const OmplPlannerOptions& options)
    : impl_(std::make_unique<Impl>(map, options)) {
  options.Check();
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  // OMPL's seed is process-wide and can only be set before its first random number: the first
  // planner of a process sets it.
  static std::once_flag seeded;
  std::call_once(seeded, [&] { ompl::RNG::setSeed(options.seed); });
  impl_->Build();
}

OmplPlanner::~OmplPlanner() = default;

std::string OmplPlanner::name() const {
  return impl_->options.algorithm == OmplPlannerOptions::Algorithm::kRrtStar ? "rrtstar" : "prm";
}

void OmplPlanner::Clear() { impl_->planner->clear(); }

PlanResult OmplPlanner::Solve(const PlanRequest& request) {
  const auto start_time = std::chrono::steady_clock::now();
  PlanResult result;
  Impl& m = *impl_;
  if (!request.start.IsFinite() || !m.navigability.IsPositionFree(request.start.position)) {
    result.status = PlanResult::Status::kInvalidStart;
    return result;
  }
  if (!request.goal.IsFinite() || !m.navigability.IsPositionFree(request.goal.position)) {
    result.status = PlanResult::Status::kInvalidGoal;
    return result;
  }
  m.planner->clear();
  ob::ScopedState<> start(m.si), goal(m.si);
  m.conversions.FromPose(request.start, start.get());
  m.conversions.FromPose(request.goal, goal.get());
  auto pdef = std::make_shared<ob::ProblemDefinition>(m.si);
  pdef->setStartAndGoalStates(start, goal, request.goal_tolerance);
  auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(m.si);
  // OMPL's idiom for "stop at the first solution": any cost satisfies an infinite threshold, and
  // RRT* and PRM return as soon as the objective is satisfied.
  if (m.options.stop_at_first_solution) objective->setCostThreshold(ob::Cost(std::numeric_limits<double>::infinity()));
  pdef->setOptimizationObjective(objective);
  m.planner->setProblemDefinition(pdef);
  if (!m.planner->isSetup()) m.planner->setup();
  // One time budget over every round; each round a fresh count of max_iterations (a named object:
  // its conversion to a PlannerTerminationCondition refers to it).
  const ob::PlannerTerminationCondition timed = ob::timedPlannerTerminationCondition(request.time_budget);
  ob::PlannerStatus status = ob::PlannerStatus::UNKNOWN;
  const auto reached = [&] { return status == ob::PlannerStatus::EXACT_SOLUTION && !pdef->hasApproximateSolution(); };
  for (int round = 0; round < m.options.budget_rounds && !timed() && !reached(); ++round) {
    ob::IterationTerminationCondition iterations(unsigned(std::max(1, request.max_iterations)));
    status = m.planner->solve(ob::plannerOrTerminationCondition(timed, iterations));
    result.rounds = round + 1;
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  ob::PlannerData data(m.si);
  m.planner->getPlannerData(data);
  result.iterations = int(data.numVertices());
  if (!pdef->hasSolution()) {
    result.status = PlanResult::Status::kNoPath;
    return result;
  }
  const auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
  for (std::size_t i = 0; i < path->getStateCount(); ++i) result.path.push_back(m.conversions.ToPose(path->getState(i)));
  result.status = reached() ? PlanResult::Status::kReachedGoal : PlanResult::Status::kPartial;
  result.length = PathLength(result.path);
  result.cost = path->length();
  return result;
}

}  // namespace scenic
