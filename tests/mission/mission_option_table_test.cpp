// One declaration per mission option (mission/mission_option_table.h): the ranges it declares are
// the ones MissionOptions::Check enforces, the defaults lie inside them, and the server's configure
// reads and returns every declared field (the experiment's command line is checked against the
// same list by server_test.py, which compares --help with configure's reply).
#include "mission/mission_option_table.h"

#include <cmath>
#include <set>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "server/request.h"

namespace scenic {
namespace {

std::string CheckFailure(const MissionOptions& o) {
  try {
    o.Check();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

void SetNumber(const MissionOptionField& field, double value, MissionOptions* o) {
  std::visit(
      [&](auto m) {
        using T = std::remove_reference_t<decltype(o->*m)>;
        if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) o->*m = T(value);
      },
      field.member);
}

TEST(MissionOptionTableTest, NamesAreUniqueSnakeCaseAndFindable) {
  std::set<std::string> names;
  for (const MissionOptionField& f : MissionOptionFields()) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    EXPECT_EQ(f.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz_0123456789"), std::string::npos) << f.name;
    EXPECT_FALSE(f.help.empty()) << f.name;
    EXPECT_EQ(FindMissionOption(f.name), &f);
  }
  EXPECT_EQ(FindMissionOption("se2_height"), nullptr);
  EXPECT_NE(FindMissionOption("camera_height"), nullptr);
}

TEST(MissionOptionTableTest, RangeRulesReadAsTheyCheck) {
  const OptionRange unit{0, 1, false, false}, open_left{0, 5, true, false};
  EXPECT_EQ(unit.Rule(), "must be in [0, 1]");
  EXPECT_EQ(open_left.Rule(), "must be in (0, 5]");
  EXPECT_TRUE(unit.Contains(0) && unit.Contains(1));
  EXPECT_FALSE(open_left.Contains(0));
  EXPECT_TRUE(open_left.Contains(5));
  EXPECT_FALSE(unit.Contains(std::nan("")));
  EXPECT_FALSE(OptionRange{}.Contains(INFINITY));
  EXPECT_EQ(OptionRange{}.Rule(), "must be finite");
  EXPECT_EQ((OptionRange{1, 1e300, false, false}.Rule()), "must be >= 1");
  EXPECT_EQ(OptionRange::Above(0).Rule(), "must be > 0");
  EXPECT_FALSE(OptionRange::AtLeast(0).Contains(INFINITY));
}

// Every declared range is what Check enforces: the default lies inside it, and a value just past
// either finite end fails with the field's own name.
TEST(MissionOptionTableTest, CheckEnforcesEveryDeclaredRangeAndTheDefaultsLieInside) {
  ASSERT_EQ(CheckFailure(MissionOptions{}), "");
  int ends = 0;
  for (const MissionOptionField& f : MissionOptionFields()) {
    if (!f.range) continue;
    EXPECT_TRUE(f.range->Contains(NumericValue(f, MissionOptions{}))) << f.name;
    const bool integer = !std::holds_alternative<double MissionOptions::*>(f.member);
    const double nudge = integer ? 1 : 1e-9 * std::max(1.0, std::abs(f.range->max));
    for (const auto& [end, outside, finite] :
         {std::tuple{f.range->min, f.range->min_open ? f.range->min : f.range->min - nudge, f.range->min > -1e299},
          std::tuple{f.range->max, f.range->max_open ? f.range->max : f.range->max + nudge, f.range->max < 1e299}}) {
      if (!finite) continue;
      MissionOptions o;
      SetNumber(f, outside, &o);
      EXPECT_EQ(CheckFailure(o).rfind("MissionOptions." + f.name + " must be", 0), 0u) << f.name << " at " << end << ": " << CheckFailure(o);
      ++ends;
    }
    if (!integer) {  // (a NaN has no integer to be cast to)
      MissionOptions o;
      SetNumber(f, std::nan(""), &o);
      EXPECT_NE(CheckFailure(o), "") << f.name << " took NaN";
    }
  }
  EXPECT_GE(ends, 25);
}

// A value of every declared field, other than its default, that Check accepts. The two tie rules
// exclude each other, so one set changes nearest_tie and the other random_tie.
MissionOptions EveryFieldChanged(bool random_tie) {
  MissionOptions o;
  o.resolution = 0.1;
  o.gamma = 0.4;
  o.lambda_unit = 0.5;
  o.look_through = 0.25;
  o.gain = ViewGain::kEntropy;
  o.alpha = 4;
  o.weight_baseline = 2;
  o.weight_vergence = 3;
  o.weight_intersection = 4;
  o.min_covisible_share = 0.2;
  o.never_sit = !o.never_sit;
  (random_tie ? o.random_tie : o.nearest_tie) = true;
  o.goal_space = StateSpace::kSe2;
  o.plan_space = StateSpace::kYaw;
  o.camera_height = 0.7;
  o.particles = 500;
  o.robot_radius = 0.3;
  o.step = 0.4;
  o.max_angle_step = 0.6;
  o.plan_iterations = 700;
  o.baseline_budget_rounds = 2;
  o.plan_seconds = 12;
  o.seed = 9;
  return o;
}

TEST(MissionOptionTableTest, ConfigureReadsAndReturnsEveryDeclaredField) {
  std::set<std::string> changed_somewhere;
  for (bool random_tie : {false, true}) {
    const MissionOptions changed = EveryFieldChanged(random_tie);
    ASSERT_EQ(CheckFailure(changed), "");
    nlohmann::json request = {{"op", "configure"},
                              {"agents", {{{"position", {1, 1, 1}}, {"quaternion", {1, 0, 0, 0}}}}}};
    server::SessionRequest as_sent;
    as_sent.options = changed;
    const nlohmann::json every = server::ConfigureJson(as_sent);
    for (const MissionOptionField& f : MissionOptionFields()) {
      ASSERT_TRUE(every.contains(f.name)) << f.name << " missing from configure's reply";
      request[f.name] = every[f.name];
    }
    const server::SessionRequest parsed = server::ParseConfigure(request);
    for (const MissionOptionField& f : MissionOptionFields()) {
      const MissionOptions defaults;
      if (server::ConfigureJson({"", defaults, {}})[f.name] != every[f.name]) changed_somewhere.insert(f.name);
      EXPECT_EQ(server::ConfigureJson({"", parsed.options, {}})[f.name], every[f.name]) << f.name << " not read by configure";
    }
  }
  for (const MissionOptionField& f : MissionOptionFields())
    EXPECT_TRUE(changed_somewhere.count(f.name)) << f.name << " was not changed by the test";
  MissionOptions both;
  both.nearest_tie = both.random_tie = true;
  EXPECT_NE(CheckFailure(both).find("random_tie"), std::string::npos) << CheckFailure(both);
}

TEST(MissionOptionTableTest, ConfigureRefusesTheOldNamesAndBadKinds) {
  const nlohmann::json agents = {{{"position", {1, 1, 1}}, {"quaternion", {1, 0, 0, 0}}}};
  for (const nlohmann::json& bad : {nlohmann::json{{"agents", agents}, {"se2_height", 1.2}},
                                    nlohmann::json{{"agents", agents}, {"weights", {1, 1, 1}}},
                                    nlohmann::json{{"agents", agents}, {"particles", 1.5}},
                                    nlohmann::json{{"agents", agents}, {"never_sit", 1}},
                                    nlohmann::json{{"agents", agents}, {"goal_space", "se4"}},
                                    nlohmann::json{{"agents", agents}, {"seed", -1}},
                                    nlohmann::json{{"agents", agents}, {"step", 0}}}) {
    try {
      server::ParseConfigure(bad);
      ADD_FAILURE() << bad.dump() << " was accepted";
    } catch (const server::RequestError& e) {
      EXPECT_EQ(e.code, "invalid_field") << bad.dump();
    }
  }
}

}  // namespace
}  // namespace scenic
