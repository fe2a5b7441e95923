// Reading requests and writing results of the JSON-lines protocol (docs/protocol.md): typed field
// readers that fail with the protocol's error codes, the configure request's translation into
// the mission's options, images from base64 or files, and the JSON of results.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/session.h"

namespace scenic::server {

// A request error with its code (the reply's error.code).
struct RequestError : std::runtime_error {
  std::string code;
  RequestError(std::string c, const std::string& message) : std::runtime_error(message), code(std::move(c)) {}
};

[[noreturn]] void Invalid(const std::string& message);  // RequestError "invalid_field"

// Rejects NaN/inf anywhere in the request (nlohmann parses 1e999 as inf).
void CheckFinite(const nlohmann::json& j, const std::string& where);
const nlohmann::json* Field(const nlohmann::json& r, const char* name);
const nlohmann::json& Required(const nlohmann::json& r, const char* name);  // "missing_field"
double NumberOr(const nlohmann::json& r, const char* name, double fallback);
int IntOr(const nlohmann::json& r, const char* name, int fallback);
std::string StringOr(const nlohmann::json& r, const char* name, const std::string& fallback);
bool BoolOr(const nlohmann::json& r, const char* name, bool fallback);
Pose ParsePose(const nlohmann::json& j, const std::string& where);  // "invalid_pose"
std::vector<Pose> ParsePoses(const nlohmann::json& j, const std::string& where);
Eigen::Vector3d ParseVector(const nlohmann::json& j, const std::string& where);
std::vector<Eigen::Vector3d> ParseVectors(const nlohmann::json& j, const std::string& where);
// [xx, xy, xz, yy, yz, zz] each.
std::vector<Eigen::Matrix3d> ParseCovariances(const nlohmann::json& j);
PlannerKind ParsePlanner(const std::string& name);  // "invalid_field" listing the planners
TreeMode ParseTreeMode(const std::string& name);    // sfm or collaborative

// configure: the session's name, its mission options and its agents' starting poses. Fields
// left out keep MissionOptions' defaults, except that one "state_space" sets the goal and the
// plan space alike (a robot moves in the space it looks from) unless "plan_space" is given.
struct SessionRequest {
  std::string name = "default";
  MissionOptions options;
  std::vector<Pose> agents;
};
SessionRequest ParseConfigure(const nlohmann::json& request);
nlohmann::json ConfigureJson(const SessionRequest& session);

// A gray image from encoded bytes (PNG, JPEG, ...) or from a file; "invalid_image" otherwise.
GrayImage DecodeImage(const std::vector<unsigned char>& bytes, const std::string& where);
GrayImage ReadImage(const std::filesystem::path& path, const std::string& where);
std::vector<unsigned char> Base64Decode(const std::string& text, const std::string& where);

nlohmann::json PathJson(const PlanResult& r);
nlohmann::json ReportJson(const ObservationResult& o);
nlohmann::json GoalJson(const GoalResult& g);
nlohmann::json DecisionJson(const CollaborationDecision& d);
nlohmann::json StatsJson(const MapStats& s);
// Positions as flat [x0, y0, z0, x1, ...] arrays rounded to the millimetre (a viewer's precision,
// a third of the digits).
nlohmann::json SnapshotJson(const Snapshot& s);

}  // namespace scenic::server
