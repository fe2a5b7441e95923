#include "experiment/study.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "geometry/file_io.h"

namespace scenic {
namespace {

// Keys a study may not set per run: the sweep owns the output folder, the seeds and the threads.
const char* const kSweepOwnedKeys[] = {"seeds", "jobs", "out", "config", "threads"};
const char* const kStudyKeys[] = {"name", "base", "grid", "baseline", "claims_pairs", "resources"};
constexpr std::size_t kMaxRuns = 100000;
constexpr std::size_t kMaxNameLength = 150;

[[noreturn]] void Fail(const std::string& what) { throw std::invalid_argument("study: " + what); }

// A grid value as text: strings as they are, numbers as JSON writes them, lists joined with '+'.
std::string ValueText(const std::string& key, const nlohmann::json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (value.is_number() || value.is_boolean()) return value.dump();
  if (value.is_array()) {
    std::string text;
    for (const nlohmann::json& item : value) {
      if (item.is_array() || item.is_object() || item.is_null()) Fail("grid." + key + ": a list value may only hold strings and numbers");
      if (!text.empty()) text += '+';
      text += ValueText(key, item);
    }
    return text;
  }
  Fail("grid." + key + ": values must be strings, numbers, booleans or lists of them");
}

// A folder name's part: letters, digits and . + - kept, anything else '_'.
std::string Sanitized(const std::string& text) {
  std::string out = text;
  for (char& c : out)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '+' && c != '-') c = '_';
  return out;
}

std::uint64_t SeedOf(const nlohmann::json& value, const std::string& where) {
  if (!value.is_number_integer() || value.get<long long>() < 0) Fail(where + ": a seed must be a non-negative integer");
  return value.get<std::uint64_t>();
}

void CheckConfigKeys(const nlohmann::json& config, const std::string& where) {
  for (const auto& [key, value] : config.items()) {
    for (const char* owned : kSweepOwnedKeys)
      if (key == owned) Fail(where + "." + key + ": set by the sweep (seeds go in grid.seed, threads in resources.cores)");
    if (key.empty()) Fail(where + ": an empty key");
  }
}

std::vector<std::string> Names(const nlohmann::json& value, const std::string& key) {
  std::vector<std::string> names;
  if (value.is_string()) names.push_back(value.get<std::string>());
  else if (value.is_array())
    for (const nlohmann::json& item : value) {
      if (!item.is_string()) Fail(key + ": planner names are strings");
      names.push_back(item.get<std::string>());
    }
  else Fail(key + ": a planner name or a list of them");
  return names;
}

StudyResources ResourcesOf(const nlohmann::json& value) {
  StudyResources r;
  if (value.is_null()) return r;
  if (!value.is_object()) Fail("resources: an object");
  for (const auto& [key, v] : value.items()) {
    auto integer = [&](int* field) {
      if (!v.is_number_integer()) Fail("resources." + key + ": an integer");
      *field = v.get<int>();
    };
    auto text = [&](std::string* field) {
      if (!v.is_string()) Fail("resources." + key + ": a string");
      *field = v.get<std::string>();
    };
    if (key == "cores") integer(&r.cores);
    else if (key == "mem_mb") integer(&r.mem_mb);
    else if (key == "runtime_min") integer(&r.runtime_min);
    else if (key == "slurm_partition") text(&r.slurm_partition);
    else if (key == "slurm_account") text(&r.slurm_account);
    else Fail("resources: unknown key '" + key + "' (cores, mem_mb, runtime_min, slurm_partition, slurm_account)");
  }
  r.Check();
  return r;
}

// The runs of one grid block: the cross product of its keys' values, the last key varying fastest.
void ExpandBlock(const nlohmann::json& base, const nlohmann::json& block, const std::string& where,
                 std::vector<StudyRun>* runs) {
  if (!block.is_object() || block.empty()) Fail(where + ": an object of keys, each with a list of values");
  CheckConfigKeys(block, where);
  std::vector<std::pair<std::string, const nlohmann::json*>> axes;
  std::size_t count = 1;
  for (const auto& [key, values] : block.items()) {
    if (!values.is_array() || values.empty()) Fail(where + "." + key + ": a non-empty list of values");
    if (base.contains(key)) Fail(where + "." + key + ": also in base (a key is either fixed or varied)");
    std::set<std::string> seen;
    for (const nlohmann::json& v : values) {
      const std::string text = ValueText(key, v);
      if (text.find_first_of(",\"\n\r") != std::string::npos) Fail(where + "." + key + ": value '" + text + "' has a comma, quote or newline");
      if (!seen.insert(text).second) Fail(where + "." + key + ": value '" + text + "' repeats");
      if (key == "seed") SeedOf(v, where + ".seed");
    }
    axes.emplace_back(key, &values);
    count *= values.size();
    if (count > kMaxRuns) Fail(where + ": more than " + std::to_string(kMaxRuns) + " runs");
  }
  const std::uint64_t fixed_seed = !block.contains("seed") && base.contains("seed") ? SeedOf(base["seed"], "base.seed") : 1;
  std::vector<std::size_t> index(axes.size(), 0);
  for (std::size_t k = 0; k < count; ++k) {
    StudyRun run;
    run.seed = fixed_seed;
    run.config = base;
    std::string name;
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const auto& [key, values] = axes[a];
      const nlohmann::json& value = (*values)[index[a]];
      run.config[key] = value;
      if (!name.empty()) name += '_';
      name += Sanitized(key) + "-" + Sanitized(ValueText(key, value));
      if (key == "seed") run.seed = SeedOf(value, where + ".seed");
      else run.cell.emplace_back(key, ValueText(key, value));
    }
    if (name.size() > kMaxNameLength) {
      char hash[17];
      std::snprintf(hash, sizeof hash, "%016zx", std::hash<std::string>{}(name));
      name = name.substr(0, kMaxNameLength - 17) + "~" + hash;
    }
    run.name = name;
    runs->push_back(std::move(run));
    for (std::size_t a = axes.size(); a-- > 0;) {
      if (++index[a] < axes[a].second->size()) break;
      index[a] = 0;
    }
  }
}

std::string CellText(const std::vector<std::pair<std::string, std::string>>& cell) {
  std::string text;
  for (const auto& [key, value] : cell) {
    if (!text.empty()) text += ", ";
    text += key + " = " + value;
  }
  return text.empty() ? "(one cell)" : text;
}

std::string Fixed(double value, int digits, bool sign = false) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, sign ? "%+.*f" : "%.*f", digits, value);
  return buffer;
}

}  // namespace

void StudyResources::Check() const {
  if (cores < 1 || cores > 1024) Fail("resources.cores must be in [1, 1024]");
  if (mem_mb < 64) Fail("resources.mem_mb must be at least 64");
  if (runtime_min < 1) Fail("resources.runtime_min must be at least 1");
}

Study ParseStudy(const nlohmann::json& spec, const std::string& default_name) {
  if (!spec.is_object()) Fail("the study must be a JSON object");
  for (const auto& [key, value] : spec.items())
    if (std::find(std::begin(kStudyKeys), std::end(kStudyKeys), key) == std::end(kStudyKeys))
      Fail("unknown key '" + key + "' (name, base, grid, baseline, claims_pairs, resources)");
  Study study;
  study.spec = spec;
  study.name = default_name;
  if (spec.contains("name")) {
    if (!spec["name"].is_string()) Fail("name: a string");
    study.name = spec["name"].get<std::string>();
  }
  if (study.name.empty()) Fail("name: empty");
  const nlohmann::json base = spec.value("base", nlohmann::json::object());
  if (!base.is_object()) Fail("base: an experiment config object");
  CheckConfigKeys(base, "base");
  if (!spec.contains("grid")) Fail("grid: missing (an object of lists, e.g. {\"seed\": [1, 2, 3]})");
  const nlohmann::json& grid = spec["grid"];
  if (grid.is_array()) {
    if (grid.empty()) Fail("grid: an empty list of blocks");
    for (std::size_t b = 0; b < grid.size(); ++b) ExpandBlock(base, grid[b], "grid[" + std::to_string(b) + "]", &study.runs);
  } else {
    ExpandBlock(base, grid, "grid", &study.runs);
  }
  if (study.runs.size() > kMaxRuns) Fail("more than " + std::to_string(kMaxRuns) + " runs");
  std::set<std::string> names, keys;
  for (const StudyRun& run : study.runs) {
    if (!names.insert(run.name).second) Fail("run '" + run.name + "' appears twice (two grid values give one folder name)");
    for (const auto& [key, value] : run.cell) keys.insert(key);
  }
  study.cell_keys.assign(keys.begin(), keys.end());
  if (spec.contains("baseline")) study.baselines = Names(spec["baseline"], "baseline");
  if (spec.contains("claims_pairs")) {
    if (!spec["claims_pairs"].is_array()) Fail("claims_pairs: a list of pair counts");
    for (const nlohmann::json& p : spec["claims_pairs"]) {
      if (!p.is_number_integer() || p.get<int>() < 1) Fail("claims_pairs: positive integers");
      study.claims_pairs.push_back(p.get<int>());
    }
  }
  study.resources = ResourcesOf(spec.value("resources", nlohmann::json()));
  return study;
}

nlohmann::json StudyManifest(const Study& study) {
  nlohmann::json manifest;
  manifest["name"] = study.name;
  manifest["spec"] = study.spec;
  const StudyResources& r = study.resources;
  manifest["resources"] = {{"cores", r.cores}, {"mem_mb", r.mem_mb}, {"runtime_min", r.runtime_min},
                           {"slurm_partition", r.slurm_partition}, {"slurm_account", r.slurm_account}};
  manifest["runs"] = nlohmann::json::array();
  for (const StudyRun& run : study.runs) {
    nlohmann::json cell = nlohmann::json::object();
    for (const auto& [key, value] : run.cell) cell[key] = value;
    manifest["runs"].push_back({{"name", run.name}, {"seed", run.seed}, {"cell", cell}});
  }
  return manifest;
}

std::vector<CellAggregate> AggregateStudy(const Study& study,
                                          const std::map<std::string, std::vector<MetricsRow>>& results) {
  std::vector<CellAggregate> cells;
  std::vector<std::vector<SeedRun>> runs_of_cell;
  for (const StudyRun& run : study.runs) {
    auto it = std::find_if(cells.begin(), cells.end(), [&](const CellAggregate& c) { return c.cell == run.cell; });
    if (it == cells.end()) {
      cells.push_back({run.cell, {}, {}, {}});
      runs_of_cell.emplace_back();
      it = std::prev(cells.end());
    }
    const auto found = results.find(run.name);
    if (found == results.end()) {
      it->missing_runs.push_back(run.name);
      continue;
    }
    it->seeds.push_back(run.seed);
    runs_of_cell[std::size_t(it - cells.begin())].push_back({run.seed, found->second});
  }
  for (std::size_t c = 0; c < cells.size(); ++c)
    if (!runs_of_cell[c].empty()) cells[c].rows = AggregateAgainstBaselines(runs_of_cell[c], study.baselines);
  return cells;
}

std::map<std::string, std::vector<MetricsRow>> ReadStudyResults(const Study& study, const std::filesystem::path& dir) {
  std::map<std::string, std::vector<MetricsRow>> results;
  for (const StudyRun& run : study.runs) {
    const std::filesystem::path metrics = dir / "runs" / run.name / "metrics.csv";
    if (std::filesystem::exists(metrics)) results[run.name] = ReadMetricsCsv(metrics);
  }
  return results;
}

std::string ClaimsMarkdown(const Study& study, const std::vector<CellAggregate>& cells) {
  std::ostringstream md;
  md << "# Study `" << study.name << "`: claims\n\n"
     << "Mean [95 % confidence interval] over the seeds (Student t); differences are paired seed by seed.\n"
     << "A difference reads *higher* or *lower* only where its interval excludes 0. Mean error in mm.\n";
  // The rows at the claims pair counts, and each series' last (where its runs ended: batch's final).
  const auto wanted = [&](const std::vector<AggregateRow>& rows, const AggregateRow& row) {
    if (std::find(study.claims_pairs.begin(), study.claims_pairs.end(), row.pairs) != study.claims_pairs.end()) return true;
    for (const AggregateRow& other : rows)
      if (other.planner == row.planner && other.baseline == row.baseline && other.pairs > row.pairs) return false;
    return true;
  };
  const auto cell_of = [](const AggregateRow& row, const std::string& metric, const std::vector<AggregateRow>& rows) {
    for (const AggregateRow& r : rows)
      if (r.planner == row.planner && r.baseline == row.baseline && r.pairs == row.pairs && r.metric == metric) return &r;
    return static_cast<const AggregateRow*>(nullptr);
  };
  const auto text = [](const AggregateRow* r, bool difference) -> std::string {
    if (r == nullptr) return "–";
    const double scale = r->metric == "mean_error" ? 1000 : 1;
    const int digits = r->metric == "mean_error" ? 2 : 3;
    std::string s = Fixed(r->interval.mean * scale, digits, difference) + " [" + Fixed(r->interval.low * scale, digits, difference) +
                    ", " + Fixed(r->interval.high * scale, digits, difference) + "]";
    if (difference && r->interval.n >= 2)
      s += r->interval.low > 0 ? " higher" : r->interval.high < 0 ? " lower" : " no difference shown";
    return s;
  };
  for (const CellAggregate& cell : cells) {
    md << "\n## " << CellText(cell.cell) << "\n\nSeeds:";
    for (std::uint64_t seed : cell.seeds) md << " " << seed;
    if (cell.seeds.empty()) md << " none";
    md << ".";
    if (!cell.missing_runs.empty()) {
      md << " **Missing runs (failed or not run), left out:**";
      for (const std::string& name : cell.missing_runs) md << " `" << name << "`";
      md << ".";
    }
    md << "\n";
    for (const bool difference : {false, true}) {
      std::vector<const AggregateRow*> shown;
      for (const AggregateRow& row : cell.rows)
        if (row.metric == "coverage" && row.baseline.empty() != difference && wanted(cell.rows, row)) shown.push_back(&row);
      if (shown.empty()) continue;
      md << "\n| " << (difference ? "planner − baseline" : "planner") << " | pairs | seeds | coverage | mean error | outlier ratio |\n"
         << "|---|---|---|---|---|---|\n";
      for (const AggregateRow* row : shown)
        md << "| " << row->planner << (difference ? " − " + row->baseline : "") << " | " << row->pairs << " | "
           << row->interval.n << " | " << text(row, difference) << " | " << text(cell_of(*row, "mean_error", cell.rows), difference)
           << " | " << text(cell_of(*row, "outlier_ratio", cell.rows), difference) << " |\n";
    }
  }
  return md.str();
}

void WriteStudyAggregate(const Study& study, const std::vector<CellAggregate>& cells, const std::filesystem::path& dir) {
  std::ostringstream csv;
  for (const std::string& key : study.cell_keys) csv << key << ',';
  csv << kAggregateCsvHeader << '\n';
  nlohmann::json json;
  json["study"] = study.name;
  json["confidence"] = 0.95;
  json["cell_keys"] = study.cell_keys;
  json["baselines"] = study.baselines;
  json["cells"] = nlohmann::json::array();
  for (const CellAggregate& cell : cells) {
    std::map<std::string, std::string> values(cell.cell.begin(), cell.cell.end());
    nlohmann::json rows = nlohmann::json::array();
    for (const AggregateRow& r : cell.rows) {
      for (const std::string& key : study.cell_keys) csv << (values.count(key) ? values[key] : "") << ',';
      csv << AggregateCsvFields(r) << '\n';
      rows.push_back(AggregateRowJson(r));
    }
    json["cells"].push_back({{"cell", values}, {"seeds", cell.seeds}, {"missing_runs", cell.missing_runs}, {"rows", rows}});
  }
  WriteFileAtomically(dir / "aggregate.csv", csv.str());
  WriteFileAtomically(dir / "aggregate.json", json.dump(2) + "\n");
  WriteFileAtomically(dir / "claims.md", ClaimsMarkdown(study, cells));
}

}  // namespace scenic
