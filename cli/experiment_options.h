// The experiment's options as the command line and JSON configs name them: one table (name,
// argument, help, setter, current value) that parsing, configs, study checks and --help share.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "experiment/experiment.h"
#include "geometry/mesh.h"

namespace scenic::cli {

struct SceneChoice {
  std::string name = "room";  // a built-in scene (geometry/scenes.h) or a mesh file
  MeshLoadOptions mesh;
};

struct Option {
  std::string name, argument, help;
  std::function<void(const std::string&)> set;
  std::function<std::string()> current;
};

// Comma-separated items, empty ones dropped; and joined back.
std::vector<std::string> Split(const std::string& list);
std::string JoinText(const std::vector<std::string>& items);

// The table over `o`, `scene` and `threads` (the process's worker threads).
std::vector<Option> MakeOptions(ExperimentOptions* o, SceneChoice* scene, int* threads);
// --quick: a small run for tests (8 pairs, synthetic sensor, 200 particles).
void ApplyQuick(ExperimentOptions* o);
// Sets option `name` from its text; std::invalid_argument naming it for a bad value or name.
void Set(std::vector<Option>& options, const std::string& name, const std::string& value);

}  // namespace scenic::cli
