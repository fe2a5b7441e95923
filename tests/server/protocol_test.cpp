// The protocol's handlers called in-process, one op at a time (no socket, no server process):
// the table covers every listed op, each op's result has its documented fields, and bad requests
// give their error codes and change nothing.
#include "server/protocol.h"

#include <array>
#include <chrono>
#include <cmath>
#include <future>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/request.h"
#include "server/request_queue.h"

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
  EXPECT_EQ(std::set<std::string>(ops.begin(), ops.end()).size(), 14u);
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

// A line through HandleLine on a connection that lasts.
Json ReplyOn(Protocol* protocol, ConnectionState* connection, const Json& request) {
  return Json::parse(protocol->HandleLine(request.dump(), connection, std::chrono::steady_clock::now()));
}

TEST(ProtocolTest, SnapshotHoldsTheMapAgentsGoalsAndPathsAtItsVersion) {
  Protocol protocol{ServerOptions{}};
  ASSERT_TRUE(Reply(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"particles", 200}})["ok"].get<bool>());
  const Json empty = Reply(&protocol, {{"op", "snapshot"}});
  ASSERT_TRUE(empty["ok"].get<bool>()) << empty.dump();
  EXPECT_EQ(empty["result"]["version"], 1);
  EXPECT_EQ(empty["result"]["occupied"].size(), 0u);
  EXPECT_TRUE(empty["result"]["goals"][0].is_null());  // no goal asked for yet
  ASSERT_TRUE(Reply(&protocol, RoomObservation())["ok"].get<bool>());
  ASSERT_TRUE(Reply(&protocol, {{"op", "goal"}, {"agent", 0}})["ok"].get<bool>());
  ASSERT_TRUE(Reply(&protocol, {{"op", "path"}, {"agent", 0}, {"planner", "rrtstar"}, {"time_budget", 20}})["ok"].get<bool>());
  const Json stats = Reply(&protocol, {{"op", "map_stats"}})["result"];
  const Json s = Reply(&protocol, {{"op", "snapshot"}})["result"];
  EXPECT_EQ(s["version"], 2);
  EXPECT_EQ(s["level"], 0);  // under the default limit: every voxel
  EXPECT_DOUBLE_EQ(s["cell"].get<double>(), 0.05);
  EXPECT_EQ(s["totals"]["occupied"], stats["occupied"]);
  EXPECT_EQ(s["occupied"].size(), 3 * stats["occupied"].get<std::size_t>());
  EXPECT_EQ(s["frontier"].size(), 3 * stats["frontier"].get<std::size_t>());
  EXPECT_EQ(s["points"].size(), 3 * stats["points"].get<std::size_t>());
  EXPECT_EQ(s["agents"].size(), 2u);
  EXPECT_FALSE(s["goals"][0].is_null());
  EXPECT_TRUE(s["goals"][1].is_null());
  EXPECT_GE(s["paths"][0].size(), 1u);
  EXPECT_EQ(s["paths"][1].size(), 0u);
  EXPECT_EQ(s["particles"][0].size(), 4u * 200);  // x, y, z, weight
  // Every coordinate is rounded to the millimetre.
  for (const Json& v : s["occupied"]) EXPECT_NEAR(v.get<double>() * 1000, std::round(v.get<double>() * 1000), 1e-6);
}

TEST(ProtocolTest, SnapshotCoarsensPastItsLimitsAndRefusesImpossibleOnes) {
  Protocol protocol{ServerOptions{}};
  ASSERT_TRUE(Reply(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"particles", 200}})["ok"].get<bool>());
  ASSERT_TRUE(Reply(&protocol, RoomObservation())["ok"].get<bool>());
  const Json full = Reply(&protocol, {{"op", "snapshot"}})["result"];
  const Json s = Reply(&protocol, {{"op", "snapshot"}, {"max_voxels", 300}, {"max_points", 10}, {"particles", false}})["result"];
  const int level = s["level"].get<int>();
  EXPECT_GE(level, 1);
  EXPECT_DOUBLE_EQ(s["cell"].get<double>(), 0.05 * double(1 << level));
  EXPECT_LE(s["occupied"].size() / 3 + s["frontier"].size() / 3, 300u);
  EXPECT_GT(s["occupied"].size(), 0u);
  EXPECT_EQ(s["totals"], full["totals"]);  // the totals are the map's, not the coarse cells'
  const std::size_t points = full["totals"]["points"].get<std::size_t>();
  EXPECT_EQ(s["point_stride"].get<std::size_t>(), (points + 9) / 10);
  EXPECT_LE(s["points"].size(), 30u);
  EXPECT_EQ(s["particles"][0].size(), 0u);
  // A coarse cell holds its voxels: every occupied voxel centre lies in some occupied cell.
  const double cell = s["cell"].get<double>();
  std::set<std::array<long, 3>> cells;
  for (std::size_t i = 0; i < s["occupied"].size(); i += 3)
    cells.insert({std::lround(std::floor(s["occupied"][i].get<double>() / cell)), std::lround(std::floor(s["occupied"][i + 1].get<double>() / cell)),
                  std::lround(std::floor(s["occupied"][i + 2].get<double>() / cell))});
  for (std::size_t i = 0; i < full["occupied"].size(); i += 3)
    EXPECT_TRUE(cells.count({std::lround(std::floor(full["occupied"][i].get<double>() / cell)),
                             std::lround(std::floor(full["occupied"][i + 1].get<double>() / cell)),
                             std::lround(std::floor(full["occupied"][i + 2].get<double>() / cell))}));
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "snapshot"}, {"max_voxels", 0}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "snapshot"}, {"max_points", 1e9}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "snapshot"}, {"max_particles", -3}}), "invalid_field");
  EXPECT_EQ(ErrorCode(&protocol, {{"op", "snapshot"}, {"session", "other"}}), "not_configured");
}

TEST(ProtocolTest, WatchNeedsAPushTransportAndReportsEachKindOfChange) {
  Protocol protocol{ServerOptions{}};
  ASSERT_TRUE(Reply(&protocol, {{"op", "configure"}, {"agents", Agents()}, {"particles", 200}})["ok"].get<bool>());
  ConnectionState tcp;
  EXPECT_EQ(ReplyOn(&protocol, &tcp, {{"op", "watch"}})["error"]["code"], "unsupported");
  ConnectionState ws;
  ws.can_push = true;
  const Json watching = ReplyOn(&protocol, &ws, {{"op", "watch"}});
  ASSERT_TRUE(watching["ok"].get<bool>()) << watching.dump();
  EXPECT_EQ(watching["result"]["version"], 1);
  EXPECT_TRUE(protocol.WatchEvents(&ws).empty());  // nothing changed yet
  EXPECT_TRUE(protocol.WatchEvents(&tcp).empty());  // not watching
  ASSERT_TRUE(Reply(&protocol, RoomObservation())["ok"].get<bool>());
  std::vector<std::string> events = protocol.WatchEvents(&ws);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(Json::parse(events[0]), Json({{"event", "map_changed"}, {"version", 2}, {"session", "default"}}));
  EXPECT_TRUE(protocol.WatchEvents(&ws).empty());  // each change is told once
  ASSERT_TRUE(Reply(&protocol, {{"op", "goal"}, {"agent", 1}})["ok"].get<bool>());
  events = protocol.WatchEvents(&ws);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(Json::parse(events[0])["event"], "agents_changed");
  ASSERT_TRUE(Reply(&protocol, {{"op", "configure"}, {"agents", Agents()}})["ok"].get<bool>());
  events = protocol.WatchEvents(&ws);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(Json::parse(events[0])["event"], "session_replaced");
  EXPECT_EQ(ReplyOn(&protocol, &ws, {{"op", "watch"}, {"enable", false}})["result"]["watching"], false);
  ASSERT_TRUE(Reply(&protocol, RoomObservation())["ok"].get<bool>());
  EXPECT_TRUE(protocol.WatchEvents(&ws).empty());
  EXPECT_EQ(ReplyOn(&protocol, &ws, {{"op", "watch"}, {"session", "nope"}})["error"]["code"], "not_configured");
}

// The workers take the ops a robot waits on first, oldest first within each lane; the op is read
// from the line without parsing it, and a line it cannot read is not urgent.
TEST(RequestQueueTest, GoalsPathsAndJointPlansGoFirstInArrivalOrder) {
  EXPECT_TRUE(IsUrgentRequest(R"({"id": 1, "op": "goal", "agent": 0})"));
  EXPECT_TRUE(IsUrgentRequest(R"({"op":"path"})"));
  EXPECT_TRUE(IsUrgentRequest(R"({"op" :  "plan_joint", "time_budget": 2})"));
  for (const char* other : {R"({"op": "cost", "poses": []})", R"({"op": "goals"})", R"({"op": 3})", R"({"op": "go)",
                            R"({"session": "goal"})", "not json", ""})
    EXPECT_FALSE(IsUrgentRequest(other)) << other;
  RequestQueue queue;
  std::vector<std::string> order;
  const auto job = [&order](std::string name) { return [&order, name] { order.push_back(name); }; };
  queue.Push(job("cost 1"), false);
  queue.Push(job("goal 1"), true);
  queue.Push(job("cost 2"), false);
  queue.Push(job("path 1"), true);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(queue.RunNext());
  EXPECT_EQ(order, (std::vector<std::string>{"goal 1", "path 1", "cost 1", "cost 2"}));
  EXPECT_FALSE(queue.RunNext());
}

// Another request taken while a goal runs waits for it to finish (within the bound), then starts;
// with a bound it waits no longer than the bound; with none it starts at once.
TEST(RequestQueueTest, OtherRequestsWaitForTheUrgentOnesRunningWithinTheBound) {
  using namespace std::chrono_literals;
  for (const auto bound : {RequestQueue::Clock::duration(10s), RequestQueue::Clock::duration(50ms), RequestQueue::Clock::duration(0)}) {
    RequestQueue queue(bound);
    std::mutex m;
    std::vector<std::string> order;
    const auto note = [&](const char* what) {
      std::lock_guard lock(m);
      order.push_back(what);
    };
    std::promise<void> goal_started, release_goal;
    std::shared_future<void> released = release_goal.get_future().share();
    queue.Push([&] {
      goal_started.set_value();
      if (released.wait_for(20s) != std::future_status::ready) note("goal timed out");
      note("goal done");
    }, true);
    std::thread urgent([&] { queue.RunNext(); });
    goal_started.get_future().wait();
    queue.Push([&] { note("cost ran"); }, false);
    const auto start = RequestQueue::Clock::now();
    std::thread other([&] { queue.RunNext(); });
    std::this_thread::sleep_for(1s);  // far longer than the short bound, far shorter than the long one
    release_goal.set_value();
    urgent.join();
    other.join();
    const double waited_s = std::chrono::duration<double>(RequestQueue::Clock::now() - start).count();
    if (bound == RequestQueue::Clock::duration(10s)) {
      EXPECT_EQ(order, (std::vector<std::string>{"goal done", "cost ran"}));
      EXPECT_LT(waited_s, 5.0);  // woken by the goal's end, not by the bound
    } else {
      EXPECT_EQ(order, (std::vector<std::string>{"cost ran", "goal done"})) << "bound " << bound.count();
    }
  }
}

}  // namespace
}  // namespace scenic::server
