// Programs the subcommands start: snakemake and the figure scripts (`scenic sweep`), a headless
// Chromium (`scenic view --screenshot`).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace scenic::cli {

// The first executable `program` in a folder of $PATH, or nullopt.
std::optional<std::filesystem::path> FindOnPath(const std::string& program);

// A program found on PATH, started at construction. With a `log`, its standard output and error
// go to that file and it leads a process group of its own, which the destructor kills if it is
// still running (a browser's helper processes with it); without, it shares this process's streams
// and group. Throws std::runtime_error if it cannot be started.
class ChildProcess {
 public:
  explicit ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& log = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  bool Exited();  // without waiting
  int Wait();     // its exit status (128 + the signal if a signal ended it)

 private:
  pid_t pid_ = -1;
  bool own_group_ = false;
};

// Runs a program found on PATH with this process's standard streams; returns its exit status.
int RunProgram(const std::vector<std::string>& argv);

}  // namespace scenic::cli
