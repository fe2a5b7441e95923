// The experiment's options as the command line and JSON configs name them: one table (cli/args.h)
// that parsing, configs, study checks and --help share; its mission options are those
// mission/mission_option_table.h declares.
#pragma once

#include <string>
#include <vector>

#include "cli/args.h"
#include "experiment/experiment.h"
#include "geometry/mesh.h"
#include "geometry/scenes.h"

namespace scenic::cli {

struct SceneChoice {
  std::string name = kDefaultScene;  // a built-in scene (geometry/scenes.h) or a mesh file
  MeshLoadOptions mesh;
};

// Comma-separated items, empty ones dropped; and joined back.
std::vector<std::string> Split(const std::string& list);
std::string JoinText(const std::vector<std::string>& items);

// The table over `o`, `scene` and `threads` (the process's worker threads).
std::vector<Option> MakeOptions(ExperimentOptions* o, SceneChoice* scene, int* threads);
// --quick: a small run for tests (8 pairs, synthetic sensor, 200 particles).
void ApplyQuick(ExperimentOptions* o);
// Set (cli/args.h) on the experiment's table; an option's old name is refused with its new one.
void SetExperimentOption(std::vector<Option>& table, const std::string& name, const std::string& value);

}  // namespace scenic::cli
