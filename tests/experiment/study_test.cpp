// A study's expansion into runs and its per-cell aggregate, on hand-computed cases.
#include "experiment/study.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace scenic {
namespace {

nlohmann::json Spec(const std::string& text) { return nlohmann::json::parse(text); }

TEST(ParseStudyTest, CrossesTheGridAndNamesRunsByTheirValues) {
  const Study study = ParseStudy(Spec(R"({"base": {"quick": true, "planners": ["scenic", "rrtstar"]},
                                          "grid": {"scene": ["room", "gallery"], "seed": [1, 2]},
                                          "baseline": "rrtstar"})"),
                                 "small");
  EXPECT_EQ(study.name, "small");
  ASSERT_EQ(study.runs.size(), 4u);
  // Keys in sorted order (scene, seed), the last varying fastest.
  EXPECT_EQ(study.runs[0].name, "scene-room_seed-1");
  EXPECT_EQ(study.runs[1].name, "scene-room_seed-2");
  EXPECT_EQ(study.runs[2].name, "scene-gallery_seed-1");
  EXPECT_EQ(study.runs[3].name, "scene-gallery_seed-2");
  EXPECT_EQ(study.runs[3].seed, 2u);
  ASSERT_EQ(study.runs[3].cell.size(), 1u);  // the seed is the replicate axis, not a cell key
  EXPECT_EQ(study.runs[3].cell[0], std::make_pair(std::string("scene"), std::string("gallery")));
  EXPECT_EQ(study.runs[3].config["scene"], "gallery");
  EXPECT_EQ(study.runs[3].config["seed"], 2);
  EXPECT_EQ(study.runs[3].config["quick"], true);
  EXPECT_EQ(study.runs[3].config["planners"], Spec(R"(["scenic", "rrtstar"])"));
  EXPECT_EQ(study.cell_keys, std::vector<std::string>{"scene"});
  EXPECT_EQ(study.baselines, std::vector<std::string>{"rrtstar"});
  EXPECT_EQ(study.resources.cores, 1);
}

TEST(ParseStudyTest, AddingASeedKeepsTheOtherRunsNames) {
  const Study two = ParseStudy(Spec(R"({"grid": {"gamma": [0, 0.7], "seed": [1, 2]}})"), "s");
  const Study three = ParseStudy(Spec(R"({"grid": {"gamma": [0, 0.7], "seed": [1, 2, 3]}})"), "s");
  for (const StudyRun& run : two.runs) {
    bool found = false;
    for (const StudyRun& other : three.runs) found |= other.name == run.name && other.config == run.config;
    EXPECT_TRUE(found) << run.name;
  }
  EXPECT_EQ(three.runs.size(), 6u);
  EXPECT_EQ(two.runs[2].name, "gamma-0.7_seed-1");
}

TEST(ParseStudyTest, GridBlocksAreUnitedAndListValuesJoined) {
  const Study study = ParseStudy(Spec(R"({"grid": [{"scene": ["room"], "seed": [1]},
                                                    {"gamma": [0, 1], "planners": [["scenic"]], "seed": [1]}],
                                          "resources": {"cores": 2, "mem_mb": 1000, "runtime_min": 5}})"),
                                 "s");
  ASSERT_EQ(study.runs.size(), 3u);
  EXPECT_EQ(study.runs[1].name, "gamma-0_planners-scenic_seed-1");
  EXPECT_EQ(study.cell_keys, (std::vector<std::string>{"gamma", "planners", "scene"}));
  EXPECT_EQ(study.resources.cores, 2);
  EXPECT_EQ(study.resources.runtime_min, 5);
}

TEST(ParseStudyTest, RefusesMalformedStudiesNamingTheKey) {
  auto error = [](const std::string& text) {
    try {
      ParseStudy(Spec(text), "s");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error(R"([1, 2])").find("JSON object"), std::string::npos);
  EXPECT_NE(error(R"({"base": {}})").find("grid: missing"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"scene": "room"}})").find("grid.scene"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"scene": []}})").find("non-empty list"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1, 1]}})").find("repeats"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [-1]}})").find("non-negative"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1.5]}})").find("non-negative integer"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seeds": [1]}})").find("set by the sweep"), std::string::npos);
  EXPECT_NE(error(R"({"base": {"out": "x"}, "grid": {"seed": [1]}})").find("base.out"), std::string::npos);
  EXPECT_NE(error(R"({"base": {"scene": "room"}, "grid": {"scene": ["gallery"]}})").find("also in base"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"scene": ["a,b"]}})").find("comma"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"scene": ["a/b", "a_b"]}})").find("appears twice"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1]}, "colour": 1})").find("unknown key 'colour'"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1]}, "resources": {"cores": 0}})").find("resources.cores"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1]}, "resources": {"gpus": 1}})").find("unknown key 'gpus'"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1]}, "baseline": 3})").find("baseline"), std::string::npos);
  EXPECT_NE(error(R"({"grid": {"seed": [1]}, "claims_pairs": [0]})").find("claims_pairs"), std::string::npos);
}

TEST(ParseStudyTest, ManifestGivesTheSameStudyBack) {
  const Study study = ParseStudy(Spec(R"({"name": "n", "grid": {"scene": ["room"], "seed": [3, 4]}})"), "other");
  const nlohmann::json manifest = StudyManifest(study);
  EXPECT_EQ(manifest["runs"].size(), 2u);
  EXPECT_EQ(manifest["runs"][1]["name"], "scene-room_seed-4");
  EXPECT_EQ(manifest["runs"][1]["seed"], 4);
  EXPECT_EQ(manifest["resources"]["cores"], 1);
  const Study again = ParseStudy(manifest["spec"], manifest["name"].get<std::string>());
  EXPECT_EQ(again.name, "n");
  ASSERT_EQ(again.runs.size(), study.runs.size());
  for (std::size_t i = 0; i < study.runs.size(); ++i) EXPECT_EQ(again.runs[i].name, study.runs[i].name);
}

MetricsRow Row(const std::string& planner, int pairs, double coverage, double error) {
  MetricsRow r;
  r.planner = planner;
  r.pairs = pairs;
  r.coverage = coverage;
  r.mean_error = error;
  r.outlier_ratio = 0.1;
  r.gamma = 0.7;
  return r;
}

const AggregateRow* Find(const CellAggregate& cell, const std::string& planner, const std::string& baseline,
                         const std::string& metric) {
  for (const AggregateRow& r : cell.rows)
    if (r.planner == planner && r.baseline == baseline && r.metric == metric) return &r;
  return nullptr;
}

TEST(AggregateStudyTest, CellsOverSeedsWithDifferencesAgainstTheBaselineAndMissingRuns) {
  const Study study = ParseStudy(Spec(R"({"grid": {"scene": ["room", "gallery"], "seed": [1, 2, 3]},
                                          "baseline": "rrtstar"})"),
                                 "s");
  // room: three seeds; gallery: seed 2 failed (no results).
  std::map<std::string, std::vector<MetricsRow>> results = {
      {"scene-room_seed-1", {Row("scenic", 8, 0.30, 0.010), Row("rrtstar", 8, 0.20, 0.012)}},
      {"scene-room_seed-2", {Row("scenic", 8, 0.40, 0.011), Row("rrtstar", 8, 0.25, 0.012)}},
      {"scene-room_seed-3", {Row("scenic", 8, 0.35, 0.012), Row("rrtstar", 8, 0.30, 0.012)}},
      {"scene-gallery_seed-1", {Row("scenic", 8, 0.10, 0.02), Row("rrtstar", 8, 0.20, 0.02)}},
      {"scene-gallery_seed-3", {Row("scenic", 8, 0.30, 0.02), Row("rrtstar", 8, 0.20, 0.02)}},
  };
  const std::vector<CellAggregate> cells = AggregateStudy(study, results);
  ASSERT_EQ(cells.size(), 2u);
  EXPECT_EQ(cells[0].cell[0].second, "room");
  EXPECT_EQ(cells[0].seeds, (std::vector<std::uint64_t>{1, 2, 3}));
  EXPECT_TRUE(cells[0].missing_runs.empty());
  EXPECT_EQ(cells[1].seeds, (std::vector<std::uint64_t>{1, 3}));
  EXPECT_EQ(cells[1].missing_runs, std::vector<std::string>{"scene-gallery_seed-2"});
  // room, scenic coverage 0.30, 0.40, 0.35: mean 0.35, s = 0.05, t_{0.975,2} = 4.30265273:
  // half-width 4.30265273 * 0.05 / sqrt(3) = 0.124207.
  const AggregateRow* scenic = Find(cells[0], "scenic", "", "coverage");
  ASSERT_NE(scenic, nullptr);
  EXPECT_NEAR(scenic->interval.mean, 0.35, 1e-12);
  EXPECT_NEAR(scenic->interval.high - 0.35, 0.124207, 1e-6);
  // Differences scenic - rrtstar: 0.10, 0.15, 0.05: mean 0.10, s = 0.05, same half-width.
  const AggregateRow* difference = Find(cells[0], "scenic", "rrtstar", "coverage");
  ASSERT_NE(difference, nullptr);
  EXPECT_NEAR(difference->interval.mean, 0.10, 1e-12);
  EXPECT_NEAR(difference->interval.low, 0.10 - 0.124207, 1e-6);
  EXPECT_EQ(Find(cells[0], "rrtstar", "scenic", "coverage"), nullptr);  // only against the named baseline
  // gallery over the two seeds that ran: differences -0.10 and 0.10, mean 0, t_{0.975,1} = 12.7062047.
  const AggregateRow* gallery = Find(cells[1], "scenic", "rrtstar", "coverage");
  ASSERT_NE(gallery, nullptr);
  EXPECT_EQ(gallery->interval.n, 2);
  EXPECT_NEAR(gallery->interval.mean, 0.0, 1e-12);
  EXPECT_NEAR(gallery->interval.high, 12.7062047 * std::sqrt(0.02) / std::sqrt(2.0), 1e-6);

  const std::string claims = ClaimsMarkdown(study, cells);
  EXPECT_NE(claims.find("## scene = room"), std::string::npos);
  EXPECT_NE(claims.find("| scenic − rrtstar | 8 | 3 | +0.100 [-0.024, +0.224] no difference shown"), std::string::npos)
      << claims;
  EXPECT_NE(claims.find("`scene-gallery_seed-2`"), std::string::npos);
  EXPECT_NE(claims.find("| scenic | 8 | 3 | 0.350 [0.226, 0.474] | 11.00 [8.52, 13.48] |"), std::string::npos) << claims;
}

TEST(AggregateStudyTest, SeveralBaselinesAreNotDifferencedAgainstEachOther) {
  const Study study = ParseStudy(Spec(R"({"grid": {"seed": [1, 2]}, "baseline": ["rrtstar", "prm"]})"), "s");
  const std::map<std::string, std::vector<MetricsRow>> results = {
      {"seed-1", {Row("scenic", 8, 0.3, 0.01), Row("rrtstar", 8, 0.2, 0.01), Row("prm", 8, 0.1, 0.01)}},
      {"seed-2", {Row("scenic", 8, 0.4, 0.01), Row("rrtstar", 8, 0.1, 0.01), Row("prm", 8, 0.2, 0.01)}}};
  const std::vector<CellAggregate> cells = AggregateStudy(study, results);
  ASSERT_EQ(cells.size(), 1u);
  ASSERT_NE(Find(cells[0], "scenic", "rrtstar", "coverage"), nullptr);
  EXPECT_NEAR(Find(cells[0], "scenic", "prm", "coverage")->interval.mean, 0.2, 1e-12);
  EXPECT_EQ(Find(cells[0], "prm", "rrtstar", "coverage"), nullptr);
  EXPECT_EQ(Find(cells[0], "rrtstar", "prm", "coverage"), nullptr);
}

TEST(AggregateStudyTest, ClaimsShowTheClaimsPairCountsAndEachSeriesLast) {
  const Study study = ParseStudy(Spec(R"({"grid": {"seed": [1, 2]}, "claims_pairs": [4]})"), "s");
  const std::map<std::string, std::vector<MetricsRow>> results = {
      {"seed-1", {Row("scenic", 4, 0.1, 0.01), Row("scenic", 6, 0.15, 0.01), Row("scenic", 8, 0.2, 0.01),
                  Row("batch", 4, 0.1, 0.01), Row("batch", 20, 0.9, 0.01)}},
      {"seed-2", {Row("scenic", 4, 0.1, 0.01), Row("scenic", 6, 0.15, 0.01), Row("scenic", 8, 0.2, 0.01),
                  Row("batch", 4, 0.1, 0.01), Row("batch", 20, 0.9, 0.01)}}};
  const std::string claims = ClaimsMarkdown(study, AggregateStudy(study, results));
  EXPECT_NE(claims.find("| scenic | 4 |"), std::string::npos) << claims;
  EXPECT_NE(claims.find("| scenic | 8 |"), std::string::npos) << claims;
  EXPECT_EQ(claims.find("| scenic | 6 |"), std::string::npos) << claims;
  EXPECT_NE(claims.find("| batch | 4 |"), std::string::npos) << claims;
  EXPECT_NE(claims.find("| batch | 20 | 2 | 0.900 [0.900, 0.900]"), std::string::npos) << claims;
}

TEST(AggregateStudyTest, WritesTheCellKeysAsColumnsDeterministically) {
  const Study study = ParseStudy(Spec(R"({"grid": {"scene": ["room"], "seed": [1, 2]}, "baseline": "rrtstar"})"), "s");
  const std::map<std::string, std::vector<MetricsRow>> results = {
      {"scene-room_seed-1", {Row("scenic", 8, 0.3, 0.01), Row("rrtstar", 8, 0.2, 0.01)}},
      {"scene-room_seed-2", {Row("scenic", 8, 0.4, 0.01), Row("rrtstar", 8, 0.1, 0.01)}}};
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "scenic_study_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto read = [&](const char* name) {
    std::ifstream in(dir / name);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  WriteStudyAggregate(study, AggregateStudy(study, results), dir);
  const std::string csv = read("aggregate.csv"), json = read("aggregate.json"), md = read("claims.md");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "scene,planner,baseline,pairs,metric,seeds,mean,ci_low,ci_high");
  EXPECT_NE(csv.find("\nroom,scenic,rrtstar,8,coverage,2,0.2,"), std::string::npos) << csv;
  EXPECT_EQ(nlohmann::json::parse(json)["cells"][0]["seeds"], Spec("[1, 2]"));
  WriteStudyAggregate(study, AggregateStudy(study, results), dir);
  EXPECT_EQ(read("aggregate.csv"), csv);
  EXPECT_EQ(read("aggregate.json"), json);
  EXPECT_EQ(read("claims.md"), md);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace scenic
