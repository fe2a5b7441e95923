// The experiment's files: ground_truth.ply and dataset.ply for the world; metrics.csv (one row
// per measurement), pairs.csv (one row per pair), iterations.csv (one row per agent and iteration
// of the active runs, experiment/trace.h) and summary.json (the world, the parameters, the camera
// and voxel size a viewer needs, and one record per run) for the runs. Every file is written
// atomically. (Each run's PLY files are Run::WritePly's.)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiment/experiment.h"
#include "experiment/run.h"
#include "experiment/world.h"

namespace scenic {

void WriteWorldFiles(const World& world, const std::filesystem::path& out);

class ExperimentOutputs {
 public:
  ExperimentOutputs(const World& world, const ExperimentOptions& options);
  // Records a finished run (its rows, its pairs and its summary record).
  void Add(const Run& run);
  void Write(const std::filesystem::path& out) const;
  const std::vector<MetricsRow>& rows() const { return rows_; }

 private:
  const ExperimentOptions& options_;
  nlohmann::json summary_;
  std::vector<MetricsRow> rows_;
  std::string pair_rows_;
  std::string iteration_rows_;
  std::string timing_rows_;
};

}  // namespace scenic
