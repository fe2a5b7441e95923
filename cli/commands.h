// Subcommands of the `scenic` executable. Each takes its arguments after the command name and
// returns the process exit status.
#pragma once

#include <string>
#include <vector>

namespace scenic::cli {

int RunDemo(const std::vector<std::string>& args);
int RunRender(const std::vector<std::string>& args);
int RunRecon(const std::vector<std::string>& args);
int RunExperimentCommand(const std::vector<std::string>& args);
int RunServe(const std::vector<std::string>& args);

}  // namespace scenic::cli
