// `scenic sweep`: a study (a grid of experiment runs, experiment/study.h) run through
// the Snakemake workflow (workflow/Snakefile), on this machine or on a Slurm cluster, then
// aggregated per cell. This file checks the study, writes the run folders and hands the rest to
// Snakemake, whose bookkeeping decides what still has to run.
#include <pwd.h>
#include <unistd.h>

#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiment/study.h"
#include "geometry/scenes.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "cli/process.h"
#include "geometry/file_io.h"
#include "io/json_io.h"

namespace scenic::cli {
namespace {

struct SweepArgs {
  std::string config;
  std::filesystem::path out;
  int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  int jobs = 100;  // Slurm: jobs queued at a time
  bool slurm = false, dry_run = false, aggregate_only = false, unlock = false;
  std::filesystem::path snakefile;  // empty: the one installed beside the executable
  std::string cache;                // the runs' world cache: a folder, "off", or empty for DIR/world_cache
};

std::vector<Option> SweepOptions(SweepArgs* a) {
  return {
      {"config", "FILE", "the study: {\"base\": {...}, \"grid\": {\"scene\": [...], \"seed\": [...]}, ...}", SetText(&a->config)},
      {"out", "DIR", "the study's folder (created; reused by a later sweep of the same study)", SetPath(&a->out)},
      {"cores", "N", "local: cores for all runs together", SetInteger(&a->cores, OptionRange::Closed(1, 4096)), Show(&a->cores)},
      {"slurm", "", "submit each run with sbatch (Snakemake's Slurm executor); resources per run from the study's \"resources\"",
       SetSwitch(&a->slurm)},
      {"jobs", "N", "--slurm: runs queued at a time", SetInteger(&a->jobs, OptionRange::Closed(1, 100000)), Show(&a->jobs)},
      {"dry-run", "", "show what would run, run nothing", SetSwitch(&a->dry_run)},
      {"aggregate-only", "", "aggregate the runs already in DIR (the workflow's last step)", SetSwitch(&a->aggregate_only)},
      {"unlock", "", "release DIR after an interrupted sweep (Snakemake's lock), run nothing", SetSwitch(&a->unlock)},
      {"cache", "DIR|off", "the world cache the runs share: each scene's dataset and ground truth computed once (default: "
       "DIR/world_cache, on Slurm a shared filesystem)", SetText(&a->cache)},
      {"snakefile", "FILE", "another workflow (default: the one installed with scenic)", SetPath(&a->snakefile)},
  };
}

void PrintHelp(const std::vector<Option>& table) {
  std::cout << "usage: scenic sweep --config STUDY.json --out DIR [--cores N] [--slurm [--jobs N]] [--dry-run | --unlock]\n"
               "       scenic sweep --aggregate-only --out DIR\n"
               "Runs every experiment of a study (a grid of runs, see docs/experiment.md, \"Studies\") through the\n"
               "Snakemake workflow, each into DIR/runs/<name>/ with its log, then writes DIR/aggregate.csv,\n"
               "aggregate.json, claims.md and the figures. Re-running runs only what is missing or failed.\n";
  PrintOptions(std::cout, table);
}

// The arguments; std::nullopt when --help was given (and printed).
std::optional<SweepArgs> ParseSweepArgs(const std::vector<std::string>& args) {
  SweepArgs a;
  std::vector<Option> table = SweepOptions(&a);
  if (!ParseArguments(table, "sweep", args)) {
    PrintHelp(table);
    return std::nullopt;
  }
  if (a.out.empty()) throw std::invalid_argument("--out DIR is required");
  if (a.config.empty() && !a.aggregate_only) throw std::invalid_argument("--config STUDY.json is required");
  if (a.cache.empty()) a.cache = (std::filesystem::absolute(a.out) / "world_cache").string();
  else if (a.cache != "off") a.cache = std::filesystem::absolute(a.cache).string();
  return a;
}

// Writes `text` to `path` only when it differs: Snakemake decides by modification times what to
// re-run, so an unchanged run's config must keep its time.
void WriteIfChanged(const std::filesystem::path& path, const std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (in) {
    std::ostringstream old;
    old << in.rdbuf();
    if (old.str() == text) return;
  }
  WriteFileAtomically(path, text);
}

Study ReadStudy(const std::filesystem::path& path) {
  const nlohmann::json spec = ReadJsonFile(path);
  Study study = ParseStudy(spec, path.stem().string());
  for (const StudyRun& run : study.runs) {
    // Runs execute in DIR, not here: a relative mesh path would name another file there.
    const std::string scene = run.config.value("scene", std::string(kDefaultScene));
    if (!IsBuiltInScene(scene) && std::filesystem::path(scene).is_relative())
      throw std::invalid_argument("study run " + run.name + ": scene '" + scene + "' is neither a built-in scene (" +
                                  BuiltInSceneList() + ") nor an absolute mesh path (runs execute in the study's folder)");
    CheckExperimentConfig(run.config, "study run " + run.name);
  }
  return study;
}

void WriteRunFolders(const Study& study, const std::filesystem::path& out) {
  for (const StudyRun& run : study.runs) {
    std::filesystem::create_directories(out / "runs" / run.name);
    WriteIfChanged(out / "runs" / run.name / "config.json", run.config.dump(2) + "\n");
  }
  WriteIfChanged(out / "study.json", StudyManifest(study).dump(2) + "\n");
}

std::vector<std::string> SnakemakeCommand(const SweepArgs& a, const std::filesystem::path& snakefile) {
  std::vector<std::string> argv = {"snakemake", "--snakefile", snakefile.string(), "--directory", a.out.string(),
                                   "--keep-going", "--rerun-incomplete",
                                   // A run is done when its metrics.csv is newer than its config
                                   // (the Snakefile's rule). Snakemake 7's other triggers would re-run
                                   // every finished run, deleting its results, when only the scenic
                                   // path or the Snakefile's text changed (a reinstall, an upgrade).
                                   "--rerun-triggers", "mtime",
                                   "--config", "scenic=" + Executable().string(),
                                   "plot=" + Installed("plot_sweep.py").string(), "python=/usr/bin/python3",
                                   "cache=" + a.cache};
  if (a.slurm) {
    // Snakemake submits each run with sbatch and follows it with sacct or scontrol; the aggregate
    // (a local rule) runs here.
    const std::vector<std::string> slurm = {"--slurm", "--jobs", std::to_string(a.jobs), "--latency-wait", "60",
                                            "--max-status-checks-per-second", "1"};
    argv.insert(argv.end(), slurm.begin(), slurm.end());
  } else {
    argv.push_back("--cores");
    argv.push_back(std::to_string(a.cores));
  }
  if (a.dry_run) argv.push_back("--dry-run");
  if (a.unlock) argv.push_back("--unlock");
  return argv;
}

// The aggregate of the runs that have results, with the figures. Returns the number of runs left out.
std::size_t Aggregate(const Study& study, const std::filesystem::path& out, bool figures) {
  const std::vector<CellAggregate> cells = AggregateStudy(study, ReadStudyResults(study, out));
  WriteStudyAggregate(study, cells, out);
  std::size_t missing = 0;
  for (const CellAggregate& cell : cells) missing += cell.missing_runs.size();
  if (figures && RunProgram({"/usr/bin/python3", Installed("plot_sweep.py").string(), out.string()}) != 0)
    std::cerr << "[sweep] the figures failed (the aggregate is written)\n";
  return missing;
}

// After a failed workflow: each run without results, with its log's last lines.
void ReportFailedRuns(const Study& study, const std::filesystem::path& out) {
  for (const StudyRun& run : study.runs) {
    if (std::filesystem::exists(out / "runs" / run.name / "metrics.csv")) continue;
    const std::filesystem::path log = out / "runs" / run.name / "log.txt";
    std::cerr << "[sweep] run " << run.name << " FAILED; log: " << log.string() << "\n";
    std::ifstream in(log);
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    for (std::size_t i = lines.size() > 5 ? lines.size() - 5 : 0; i < lines.size(); ++i)
      std::cerr << "    " << lines[i] << "\n";
  }
}

}  // namespace

int RunSweep(const std::vector<std::string>& args) {
  const std::optional<SweepArgs> parsed = ParseSweepArgs(args);
  if (!parsed) return 0;
  const SweepArgs& a = *parsed;
  if (a.aggregate_only) {
    const nlohmann::json manifest = ReadJsonFile(a.out / "study.json");
    if (!manifest.is_object() || !manifest.contains("spec") || !manifest.contains("name"))
      throw std::runtime_error((a.out / "study.json").string() + ": not a study manifest");
    const Study study = ParseStudy(manifest["spec"], manifest["name"].get<std::string>());
    const std::size_t missing = Aggregate(study, a.out, false);
    std::cout << "aggregate of " << study.runs.size() - missing << " of " << study.runs.size() << " runs in "
              << (a.out / "aggregate.csv").string() << ", aggregate.json, claims.md\n";
    return 0;
  }
  // Everything is checked before anything is written: a bad study leaves DIR as it was.
  const Study study = ReadStudy(a.config);
  const std::filesystem::path snakefile = a.snakefile.empty() ? Installed("Snakefile") : a.snakefile;
  Installed("plot_sweep.py");
  if (!FindOnPath("snakemake")) throw std::runtime_error("snakemake is not on PATH (scripts/setup installs Debian's snakemake)");
  std::cerr << "[sweep] study " << study.name << ": " << study.runs.size() << " runs"
            << (a.slurm ? " on Slurm" : " on " + std::to_string(a.cores) + " cores") << " into " << a.out.string() << "\n";
  std::filesystem::create_directories(a.out);
  WriteRunFolders(study, a.out);
  // Snakemake's Slurm executor looks the user's account up by $USER, which a bare shell may lack.
  if (getenv("USER") == nullptr)
    if (const passwd* user = getpwuid(getuid())) setenv("USER", user->pw_name, 1);
  const int status = RunProgram(SnakemakeCommand(a, snakefile));
  if (status == 0) {
    if (!a.dry_run && !a.unlock) std::cout << "study " << study.name << " done: " << (a.out / "claims.md").string() << ", aggregate.csv, aggregate.json, figures\n";
    return 0;
  }
  if (a.dry_run || a.unlock) return status;
  ReportFailedRuns(study, a.out);
  const std::size_t missing = Aggregate(study, a.out, true);
  std::cerr << "[sweep] " << missing << " of " << study.runs.size() << " runs have no results; the aggregate in "
            << (a.out / "aggregate.csv").string() << " leaves them out (listed in aggregate.json and claims.md).\n"
            << "[sweep] the same command again re-runs only those (after an interrupted sweep, if Snakemake says the\n"
            << "[sweep] folder is locked: scenic sweep --config ... --out DIR --unlock).\n";
  return 1;
}

}  // namespace scenic::cli
