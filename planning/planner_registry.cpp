#include "planning/planner_registry.h"

#include <array>
#include <stdexcept>

#include "planning/frontier_planner.h"
#include "planning/ompl_planners.h"
#include "planning/rhnbv_planner.h"

namespace scenic {
namespace {

constexpr std::array<PlannerKind, 5> kAllKinds = {PlannerKind::kScenic, PlannerKind::kRrtStar, PlannerKind::kPrm,
                                                  PlannerKind::kRhnbv, PlannerKind::kFrontier};

}  // namespace

std::span<const PlannerKind> AllPlannerKinds() { return kAllKinds; }

const char* ToString(PlannerKind kind) {
  switch (kind) {
    case PlannerKind::kScenic: return "scenic";
    case PlannerKind::kRrtStar: return "rrtstar";
    case PlannerKind::kPrm: return "prm";
    case PlannerKind::kRhnbv: return "rhnbv";
    case PlannerKind::kFrontier: return "frontier";
  }
  return "?";
}

std::optional<PlannerKind> ParsePlannerKind(std::string_view name) {
  for (PlannerKind kind : kAllKinds)
    if (name == ToString(kind)) return kind;
  return std::nullopt;
}

bool IsExplorationPlanner(PlannerKind kind) { return kind == PlannerKind::kRhnbv || kind == PlannerKind::kFrontier; }

std::string PlannerKindNames(const char* separator) {
  std::string names;
  for (PlannerKind kind : kAllKinds) names += (names.empty() ? "" : separator) + std::string(ToString(kind));
  return names;
}

std::unique_ptr<Planner> MakePlanner(PlannerKind kind, const VoxelMap& map, const PoseSampler& sampler,
                                     const PlannerSettings& settings) {
  if (kind == PlannerKind::kScenic) {
    if (!sampler) throw std::invalid_argument("MakePlanner: the scenic planner needs a pose sampler");
    ScenicPlannerOptions o;
    o.mode = settings.mode;
    o.other_agent = settings.other_agent;
    o.step = settings.step;
    o.max_angle_step = settings.max_angle_step;
    o.state_space = settings.state_space;
    o.stereo = settings.stereo;
    o.navigability = settings.navigability;
    o.seed = settings.seed;
    return std::make_unique<ScenicPlanner>(map, sampler, o);
  }
  if (kind == PlannerKind::kRhnbv) {
    RhnbvOptions o;  // the paper's tree and gain parameters
    o.camera = settings.camera;
    o.state_space = settings.state_space;
    o.navigability = settings.navigability;
    o.seed_branch = settings.seed_branch;
    o.seed = settings.seed;
    return std::make_unique<RhnbvPlanner>(map, o);
  }
  if (kind == PlannerKind::kFrontier) {
    FrontierOptions o;
    o.camera = settings.camera;
    o.state_space = settings.state_space;
    o.navigability = settings.navigability;
    o.range = settings.step;
    o.seed = settings.seed;
    return std::make_unique<FrontierPlanner>(map, o);
  }
  OmplPlannerOptions o;
  o.algorithm = kind == PlannerKind::kPrm ? OmplPlannerOptions::Algorithm::kPrm : OmplPlannerOptions::Algorithm::kRrtStar;
  o.range = settings.step;
  o.state_space = settings.state_space;
  o.navigability = settings.navigability;
  o.budget_rounds = settings.budget_rounds;
  o.seed = settings.seed;
  return std::make_unique<OmplPlanner>(map, o);
}

}  // namespace scenic
