#include "experiment/experiment.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "experiment/outputs.h"
#include "experiment/run.h"
#include "experiment/world.h"
#include "geometry/option_check.h"
#include "planning/planner_registry.h"

namespace scenic {

std::vector<std::string> ExperimentPlannerNames() {
  std::vector<std::string> names;
  for (PlannerKind kind : AllPlannerKinds()) names.emplace_back(ToString(kind));
  for (const char* baseline : {kBatchPlanner, "nbv-direct", "random"}) names.emplace_back(baseline);
  return names;
}

RunKind RunKindOf(const std::string& planner) { return planner == kBatchPlanner ? RunKind::kBatch : RunKind::kActive; }

namespace {
const std::pair<ExperimentOptions::SweepFamilies, const char*> kSweepFamilyNames[] = {
    {ExperimentOptions::SweepFamilies::kAll, "all"},
    {ExperimentOptions::SweepFamilies::kFound, "found"},
    {ExperimentOptions::SweepFamilies::kFrontoParallel, "fronto-parallel"}};
}  // namespace

std::string SweepFamiliesName(ExperimentOptions::SweepFamilies families) {
  for (const auto& [value, name] : kSweepFamilyNames)
    if (value == families) return name;
  throw std::logic_error("SweepFamiliesName: unknown value");
}

ExperimentOptions::SweepFamilies ParseSweepFamilies(const std::string& name) {
  for (const auto& [value, text] : kSweepFamilyNames)
    if (name == text) return value;
  throw std::invalid_argument("must be all, found or fronto-parallel, got '" + name + "'");
}

std::string RunLabel(const std::string& planner, double gamma, bool sweep) {
  if (!sweep || IsBatch(planner)) return planner;
  std::ostringstream label;
  label << planner << "_gamma" << gamma;
  return label.str();
}

void ExperimentOptions::Check() const {
  const OptionCheckFailure fail("ExperimentOptions");
  if (preset != "paper" && preset != "ground") fail("preset", preset, "must be paper or ground");
  if (planners.empty()) fail("planners", "none", "must name at least one planner");
  const std::vector<std::string> known = ExperimentPlannerNames();
  for (const auto& p : planners)
    if (std::find(known.begin(), known.end(), p) == known.end()) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      fail("planners", "'" + p + "'", ("must each be one of " + list).c_str());
    }
  using R = ExperimentRanges;
  fail.Range("agents", agents, R::kAgents);
  fail.Range("pairs", pairs, R::kPairs);
  fail.Range("feature_families", feature_families, R::kFeatureFamilies);
  dataset.Check();
  fail.Range("dataset.poses", dataset.poses, R::kDatasetPoses);
  fail.Range("snap_rotation_weight", snap_rotation_weight, R::kSnapRotationWeight);
  fail.Range("visibility_cell", visibility_cell, R::kVisibilityCell);
  fail.Range("batch_pairs", batch_pairs, R::kBatchPairs);
  if (gammas.empty()) fail("gammas", "none", "must hold at least one gamma");
  fail.Range("inlier_threshold", inlier_threshold, R::kInlierThreshold);
  fail.Range("metrics_every", metrics_every, R::kMetricsEvery);
  if (out.empty()) fail("out", "\"\"", "must name a folder");
  if (!start.empty() && int(start.size()) != agents)
    fail("start", std::to_string(start.size()) + " poses", ("must give one pose per agent (" + std::to_string(agents) + ")").c_str());
  for (const Pose& p : start)
    if (!p.position.allFinite() || !p.rotation.coeffs().allFinite()) fail("start", "a non-finite pose", "must hold finite poses");
  // The mission's own fields, each gamma among them, are checked by MissionOptions::Check, once
  // per gamma (the camera is the world's, checked with the scene), before the first run rather
  // than at its mission.
  for (double g : gammas) MissionFor(*this, PinholeCamera{}, g).Check();
}

void ApplyPreset(const std::string& name, ExperimentOptions* options) {
  if (name == "paper") {
    options->mission.goal_space = StateSpace::kYaw;
    options->mission.plan_space = StateSpace::kSe3;
    options->mission.alpha = 3.0;
    options->gammas = {0.7};
    options->inlier_threshold = 0.05;
    options->agents = 2;
  } else if (name == "ground") {
    options->mission.goal_space = StateSpace::kSe2;
    options->mission.plan_space = StateSpace::kSe2;
    options->mission.camera_height = 0.5;
    options->mission.alpha = 7.0;
    options->gammas = {0.7};
    options->inlier_threshold = 0.10;
    options->agents = 2;
  } else {
    throw std::invalid_argument("unknown preset '" + name + "' (paper, ground)");
  }
  options->mission.weight_baseline = options->mission.weight_vergence = options->mission.weight_intersection = 1.0;
  options->preset = name;
}

std::vector<MetricsRow> RunExperiment(const TriangleMesh& scene, const ExperimentOptions& options) {
  options.Check();
  const World world(scene, options);  // the scene's checks first: a refused scene writes nothing
  std::filesystem::create_directories(options.out);
  WriteWorldFiles(world, options.out);
  // Every check the runs could fail is made here, before the first planner spends its time.
  if (world.truth.empty())
    throw std::runtime_error("the visible ground truth is empty: no dataset camera sees the scene's surface");
  const std::vector<Pose> start = options.start.empty() ? InitialPoses(world, options.agents) : options.start;
  const bool has_batch = std::any_of(options.planners.begin(), options.planners.end(), IsBatch);
  if (has_batch) BatchPairs(world, options.batch_pairs);
  ExperimentOutputs outputs(world, options);
  bool batch_done = false;
  for (double gamma : options.gammas) {
    for (const std::string& planner : options.planners) {
      const bool batch = IsBatch(planner);
      if (batch && batch_done) continue;  // batch does not depend on gamma
      Run run(world, options, planner, gamma, batch ? std::vector<Pose>{world.dataset.front()} : start);
      if (batch) {
        RunBatch(&run);
        batch_done = true;
      } else {
        RunActive(&run);
      }
      run.WritePly();
      outputs.Add(run);
      outputs.Write(options.out);  // each run's results as soon as it ends: a later failure loses none of them
    }
  }
  return outputs.rows();
}

}  // namespace scenic
