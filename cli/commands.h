// Subcommands of the `scenic` executable. Each takes its arguments after the command name and
// returns the process exit status.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace scenic::cli {

int RunDemo(const std::vector<std::string>& args);
int RunRender(const std::vector<std::string>& args);
int RunRecon(const std::vector<std::string>& args);
int RunExperimentCommand(const std::vector<std::string>& args);
int RunServe(const std::vector<std::string>& args);
int RunSweep(const std::vector<std::string>& args);
int RunView(const std::vector<std::string>& args);

// Checks an experiment config (a JSON object, as `scenic experiment --config` reads it) without
// running it: keys, values and the options' Check(). Throws std::invalid_argument naming `source`.
void CheckExperimentConfig(const nlohmann::json& config, const std::string& source);

}  // namespace scenic::cli
