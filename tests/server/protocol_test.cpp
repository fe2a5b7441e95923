// The protocol's handlers called in-process, one op at a time (no socket, no server process):
// the table covers every listed op, each op's result has its documented fields, and bad requests
// give their error codes and change nothing.
#include "server/protocol.h"

#include <chrono>
#include <set>

#include <gtest/gtest.h>

#include "server/request.h"

namespace scenic::server {
namespace {

using Json = nlohmann::json;

Json Agents() {
  return Json::array({{{"position", {1.4, 1.5, 1.2}}, {"quaternion", {1, 0, 0, 0}}},
                      {{"position", {2.6, 1.5, 1.2}}, {"quaternion", {0, 0, 0, 1}}}});
}

// A line through HandleLine, parsed back.
Json Reply(Protocol* protocol, const Json& request) {
  ConnectionState connection;
  return Json::parse(protocol->HandleLine(request.dump(), &connection, std::chrono::steady_clock::now()));
}

std::string ErrorCode(Protocol* protocol, const Json& request) {
  const Json reply = Reply(protocol, request);
  EXPECT_FALSE(reply["ok"].get<bool>()) << request.dump();
  return reply["ok"].get<bool>() ? "" : reply["error"]["code"].get<std::string>();
}

// The floor and walls of a 4 x 3 m room, every 10 cm, seen from the middle.
Json RoomObservation() {
  Json points = Json::array(), covariances = Json::array();
  for (double a = 0.05; a < 4; a += 0.1)
    for (double b = 0.05; b < 2.5; b += 0.1) {
      points.push_back({a, 0.02, b});
      points.push_back({a, 2.98, b});
    }
  for (double a = 0.05; a < 3; a += 0.1)
    for (double b = 0.05; b < 2.5; b += 0.1) {
      points.push_back({0.02, a, b});
      points.push_back({3.98, a, b});
    }
  for (std::size_t i = 0; i < points.size(); ++i) covariances.push_back({1e-4, 0, 0, 1e-4, 0, 1e-4});
  return {{"op", "observe_points"}, {"points", points}, {"covariances", covariances}, {"origin", {2.0, 1.5, 1.2}}};
}

TEST(ProtocolTest, EveryListedOpHasAHandlerAndNoOtherOpIsAnswered) {
  Protocol protocol{ServerOptions{}};
  ConnectionState connection;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  const std::vector<std::string> ops = Protocol::Ops();
  EXPECT_EQ(std::set<std::string>(ops.begin(), ops.end()).size(), 12u);
  for (const std::string& op : ops) {
    try {
      protocol.Handle(op, Json::object(), &connection, deadline);
    } catch (const RequestError& e) {
      EXPECT_NE(e.code, "unknown_op") << op;  // a handler ran and refused the empty request
    }
  }
  try {
    protocol.Handle("fly", Json::object(), &connection, deadline);
    FAIL() << "an unlisted op was answered";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.code, "unknown_op");
  }
}

TEST(ProtocolTest, ConfigureObserveGoalPathAndPlanJointInProcess) {
  Protocol protocol{ServerOptions{}};
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "goal"}}), "not_configured");
  const Json configured = Reply(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"particles", 200},
                                            {"plan_iterations", 300}});
  ASSERT_TRUE(configured["ok"].get<bool>()) << configured.dump();
  EXPECT_EQ(configured["result"]["agents"], 2);
  EXPECT_EQ(configured["result"]["plan_iterations"], 300);
  EXPECT_EQ(configured["result"]["plan_space"], "yaw");  // state_space sets both spaces
  const Json observed = Reply(&protocol, RoomObservation());
  ASSERT_TRUE(observed["ok"].get<bool>()) << observed.dump().substr(0, 300);
  EXPECT_EQ(observed["result"]["map_version"], 2);
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "path"}, {"agent", 0}}), "precondition_failed");  // no goal yet
  for (int agent = 0; agent < 2; ++agent) {
    const Json goal = Reply(&protocol, {{"op", "goal"}, {"agent", agent}});
    ASSERT_TRUE(goal["ok"].get<bool>()) << goal.dump();
    EXPECT_EQ(goal["result"]["particles"]["count"], 200);
    EXPECT_TRUE(goal["result"]["iterated"].get<bool>());
  }
  const Json again = Reply(&protocol, {{"op", "goal"}, {"agent", 0}});
  EXPECT_FALSE(again["result"]["iterated"].get<bool>());  // the map has not changed
  for (const char* planner : {"scenic", "rrtstar", "prm", "rhnbv", "frontier"}) {
    const Json path = Reply(&protocol, {{"op", "path"}, {"agent", 0}, {"planner", planner}, {"time_budget", 20}});
    ASSERT_TRUE(path["ok"].get<bool>()) << path.dump();
    EXPECT_EQ(path["result"]["planner"], planner);
    EXPECT_GE(path["result"]["path"].size(), 1u);
  }
  const Json joint = Reply(&protocol, {{"op", "plan_joint"}, {"time_budget", 20}});
  ASSERT_TRUE(joint["ok"].get<bool>()) << joint.dump();
  EXPECT_EQ(joint["result"]["next_poses"].size(), 2u);
  const Json stats = Reply(&protocol, {{"op", "map_stats"}});
  EXPECT_GT(stats["result"]["occupied"].get<int>(), 1000);
  EXPECT_EQ(stats["result"]["version"], 2);
}

TEST(ProtocolTest, BadRequestsGiveTheirCodesAndChangeNothing) {
  Protocol protocol{ServerOptions{}};
  ASSERT_TRUE(Reply(&protocol, {{"op", "configure"}, {"agents", Agents()}})["ok"].get<bool>());
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"gamma", 3}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"plan_iterations", 0}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"plan_space", "se4"}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "path"}, {"planner", "astar"}}), "invalid_field");
  Json bad = RoomObservation();
  bad["covariances"][5] = {1, 0, 0, 1, 0, -1};
  EXPECT_EQ(ErrorCode(&protocol, bad), "invalid_field");
  Json outside = RoomObservation();
  outside["points"][0] = {1e6, 0, 0};
  EXPECT_EQ(ErrorCode(&protocol, outside), "invalid_field");
  const Json stats = Reply(&protocol, {{"op", "map_stats"}});
  EXPECT_EQ(stats["result"]["points"], 0);   // nothing of the rejected observations applied
  EXPECT_EQ(stats["result"]["version"], 1);
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "goal"}, {"agent", 5}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "save_map"}, {"file", "x.scmap"}}), "forbidden_path");  // no data root
}

}  // namespace
}  // namespace scenic::server
