// `scenic experiment`: the offline experiment (section 4.1) on the built-in room or --scene MESH.
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "benchmarks/experiment/experiment.h"
#include "cli/commands.h"
#include "geometry/scenes.h"

namespace scenic::cli {
namespace {

std::vector<std::string> Split(const std::string& list) {
  std::vector<std::string> items;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) items.push_back(item);
  return items;
}

void PrintHelp(const ExperimentOptions& d) {
  std::cout << "usage: scenic experiment [options]\n"
               "  --planners LIST     comma-separated of scenic,rrtstar,prm,batch (default all)\n"
               "  --pairs N           stereo pairs per planner (default " << d.pairs << ")\n"
               "  --batch-pairs N     pairs of the batch baseline (default " << d.batch_pairs << ")\n"
               "  --dataset-poses N   poses of the dense dataset trajectory (default " << d.dataset_poses << ")\n"
               "  --poses dataset|free  snap planned poses to the dataset (default dataset)\n"
               "  --particles N       SMC particles per agent (default " << d.particles << ")\n"
               "  --gamma G           NBV cost of unobserved rays (default " << d.gamma << ")\n"
               "  --alpha A           stereo baseline ratio (default " << d.alpha << ")\n"
               "  --inlier-threshold D  d_i in metres (default " << d.inlier_threshold << ")\n"
               "  --sensor images|synthetic  render and match, or the synthetic sensor (default images)\n"
               "  --metrics-every N   pairs between metric rows (default " << d.metrics_every << ")\n"
               "  --scene MESH        OBJ/PLY/OFF instead of the built-in room (--scale S, --up y|z)\n"
               "  --seed S            (default " << d.seed << ")\n"
               "  --out DIR           (default results)\n"
               "  --quick             a small run (under a minute) for tests\n";
}

}  // namespace

int RunExperimentCommand(const std::vector<std::string>& args) {
  ExperimentOptions options;
  std::string scene_path;
  MeshLoadOptions mesh_options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw std::invalid_argument(args[i] + " needs a value");
      return args[++i];
    };
    const std::string& a = args[i];
    if (a == "--planners") options.planners = Split(value());
    else if (a == "--pairs") options.pairs = std::stoi(value());
    else if (a == "--batch-pairs") options.batch_pairs = std::stoi(value());
    else if (a == "--dataset-poses") options.dataset_poses = std::stoi(value());
    else if (a == "--poses") {
      const std::string v = value();
      if (v != "dataset" && v != "free") throw std::invalid_argument("--poses must be dataset or free");
      options.snap_to_dataset = v == "dataset";
    } else if (a == "--particles") options.particles = std::stoi(value());
    else if (a == "--gamma") options.gamma = std::stod(value());
    else if (a == "--alpha") options.alpha = std::stod(value());
    else if (a == "--inlier-threshold") options.inlier_threshold = std::stod(value());
    else if (a == "--sensor") {
      const std::string v = value();
      if (v != "images" && v != "synthetic") throw std::invalid_argument("--sensor must be images or synthetic");
      options.synthetic_sensor = v == "synthetic";
    } else if (a == "--metrics-every") options.metrics_every = std::stoi(value());
    else if (a == "--scene") scene_path = value();
    else if (a == "--scale") mesh_options.scale = std::stod(value());
    else if (a == "--up") mesh_options.up = value().empty() ? '?' : value()[0];
    else if (a == "--seed") options.seed = std::stoull(value());
    else if (a == "--out") options.out = value();
    else if (a == "--quick") {
      options.pairs = 8;
      options.batch_pairs = 8;
      options.dataset_poses = 600;
      options.particles = 200;
      options.synthetic_sensor = true;
      options.metrics_every = 2;
    } else if (a == "--help") {
      PrintHelp(options);
      return 0;
    } else {
      throw std::invalid_argument("unknown option " + a);
    }
  }
  options.Check();
  const TriangleMesh scene = scene_path.empty() ? MakeDefaultRoom() : LoadMesh(scene_path, mesh_options);
  const std::vector<MetricsRow> rows = RunExperiment(scene, options);
  std::cout << std::left << std::setw(10) << "planner" << std::right << std::setw(7) << "pairs" << std::setw(10)
            << "coverage" << std::setw(12) << "mean_err_mm" << std::setw(10) << "outliers" << std::setw(9) << "points"
            << std::setw(9) << "path_m" << std::setw(9) << "seconds" << "\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i + 1 < rows.size() && rows[i + 1].planner == rows[i].planner) continue;  // last row of each planner
    const MetricsRow& r = rows[i];
    std::cout << std::left << std::setw(10) << r.planner << std::right << std::setw(7) << r.pairs << std::fixed
              << std::setprecision(3) << std::setw(10) << r.coverage << std::setprecision(2) << std::setw(12)
              << r.mean_error * 1000 << std::setprecision(3) << std::setw(10) << r.outlier_ratio << std::setw(9) << r.points
              << std::setprecision(1) << std::setw(9) << r.path_length << std::setw(9) << r.seconds << "\n";
  }
  std::cout << "results in " << options.out.string() << " (metrics.csv, summary.json)\n";
  return 0;
}

}  // namespace scenic::cli
