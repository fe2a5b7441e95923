// `scenic`: one executable with subcommands, like `git` or `colmap`.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "scenic/version.h"

namespace {

void PrintUsage(std::ostream& out) {
  out << "usage: scenic <command> [options]\n\n"
         "commands:\n"
         "  demo      build a map from scans of the built-in room and print its statistics\n"
         "  experiment  the offline experiment: planners side by side on a rendered scene, with plots\n"
         "  recon     reconstruct an image pair: points with covariances (PLY), optionally into a map\n"
         "  serve     the goal and path query server for robot controllers (docs/protocol.md)\n"
         "  render    render what a simulated camera sees (PNG, optional float depth TIFF)\n"
         "  sweep     a study: a grid of experiments through Snakemake, locally or on Slurm, aggregated\n"
         "  view      the browser viewer of an experiment's results (or --screenshot of it)\n"
         "  version   print the version\n"
         "  help      print this message\n\n"
         "Run `scenic <command> --help` for the options of a command.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintUsage(std::cerr);
    return 2;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (command == "demo") return scenic::cli::RunDemo(args);
    if (command == "render") return scenic::cli::RunRender(args);
    if (command == "recon") return scenic::cli::RunRecon(args);
    if (command == "experiment") return scenic::cli::RunExperimentCommand(args);
    if (command == "serve") return scenic::cli::RunServe(args);
    if (command == "sweep") return scenic::cli::RunSweep(args);
    if (command == "view") return scenic::cli::RunView(args);
    if (command == "version" || command == "--version") {
      std::cout << "scenic " << scenic::kVersion << "\n";
      return 0;
    }
    if (command == "help" || command == "--help" || command == "-h") {
      PrintUsage(std::cout);
      return 0;
    }
    std::cerr << "scenic: unknown command '" << command << "'\n\n";
    PrintUsage(std::cerr);
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "scenic " << command << ": error: " << e.what() << "\n";
    return 1;
  }
}
