// A study: a grid of experiment runs (scenes x seeds x planners x gammas x ...) and its aggregate,
// as `scenic sweep` runs it through the Snakemake workflow (workflow/Snakefile), locally or on a
// Slurm cluster. This file is the pure part: the study file's meaning, its expansion into runs,
// and the per-cell aggregate with its writers. Running the runs is Snakemake's job.
//
// A study file is a JSON object:
//   {"name": "paper",                        optional; the file's stem otherwise
//    "base": {...},                          an experiment config (`scenic experiment --config`
//                                            keys, plus "quick" and "preset") applied to every run
//    "grid": {"scene": ["room", "gallery"],  each key a non-empty list of values, crossed; "seed"
//             "seed": [1, 2]},               is the replicate axis, every other key makes cells;
//                                            a list of such objects is the union of their grids
//    "baseline": "rrtstar",                  optional: planner(s) every other planner (not itself
//                                            a baseline) is differenced against, seed by seed
//    "claims_pairs": [50, 150],              optional: pair counts of the claims table (besides
//                                            each series' last, which it always shows)
//    "resources": {"cores": 1, "mem_mb": 4096, "runtime_min": 120,
//                  "slurm_partition": "", "slurm_account": ""}}   per run
// Errors: every malformed or contradictory study throws std::invalid_argument naming the key;
// nothing is expanded from a study that fails.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiment/aggregate.h"

namespace scenic {

struct StudyResources {
  int cores = 1;            // threads of each run (Slurm: --cpus-per-task)
  int mem_mb = 4096;        // Slurm: --mem
  int runtime_min = 120;    // Slurm: --time
  std::string slurm_partition, slurm_account;  // empty: the cluster's defaults
  void Check() const;
};

// One run of the grid: its folder name (from its grid values, stable when the grid grows), its
// cell (grid values but the seed, as text, in key order), its seed, and its experiment config.
struct StudyRun {
  std::string name;
  std::vector<std::pair<std::string, std::string>> cell;
  std::uint64_t seed = 1;
  nlohmann::json config;
};

struct Study {
  std::string name;
  nlohmann::json spec;                 // the study file as read (kept in the run folder's manifest)
  std::vector<std::string> baselines;
  std::vector<int> claims_pairs;       // shown besides each series' largest pair count
  StudyResources resources;
  std::vector<StudyRun> runs;          // in grid order
  std::vector<std::string> cell_keys;  // every grid key but "seed", sorted
};

// Parses and expands a study file's JSON (`default_name` when it has no "name").
Study ParseStudy(const nlohmann::json& spec, const std::string& default_name);

// The manifest the workflow reads (DIR/study.json): the spec, the resources and the runs' names,
// seeds and cells. ParseStudy(manifest["spec"]) gives the same study back.
nlohmann::json StudyManifest(const Study& study);

// The aggregate of one cell over the seeds whose run has results.
struct CellAggregate {
  std::vector<std::pair<std::string, std::string>> cell;
  std::vector<std::uint64_t> seeds;        // aggregated
  std::vector<std::string> missing_runs;   // runs of the cell without results (failed or not run)
  std::vector<AggregateRow> rows;          // values, and differences against the study's baselines
};

// Cells in order of first appearance in the grid; `results` maps a run's name to its metrics rows
// (runs absent from it are missing).
std::vector<CellAggregate> AggregateStudy(const Study& study,
                                          const std::map<std::string, std::vector<MetricsRow>>& results);

// The results under DIR/runs/<name>/metrics.csv of the runs that have one.
std::map<std::string, std::vector<MetricsRow>> ReadStudyResults(const Study& study, const std::filesystem::path& dir);

// aggregate.csv (the cell keys as leading columns), aggregate.json and claims.md under `dir`,
// each written atomically. Deterministic: the same results give the same bytes.
void WriteStudyAggregate(const Study& study, const std::vector<CellAggregate>& cells, const std::filesystem::path& dir);

// The claims table in Markdown: per cell, each planner's metrics and each paired difference at the
// study's claims pair counts, with the verdict of its 95 % interval.
std::string ClaimsMarkdown(const Study& study, const std::vector<CellAggregate>& cells);

}  // namespace scenic
