// The JSON adapters the command line and the server share (the only JSON below them): cameras
// and poses as users write them. Every error names the file and the field.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "geometry/scenes.h"
#include "geometry/types.h"

namespace scenic {

nlohmann::json ReadJsonFile(const std::filesystem::path& path);
// {"fx":..,"fy":..,"cx":..,"cy":..,"width":..,"height":..,"near":..,"far":..}, Check()ed.
PinholeCamera CameraFromJson(const nlohmann::json& json, const std::string& where);
// {"position": [x, y, z], "quaternion": [w, x, y, z]} camera to world; the quaternion's norm
// must be 1 within 1e-6.
Pose PoseFromJson(const nlohmann::json& json, const std::string& where);
// The same form back: {"position": [...], "quaternion": [w, x, y, z]}.
nlohmann::json PoseToJson(const Pose& pose);

// The house's floor plan: {"corridor": [x0, y0, z0, x1, y1, z1], "rooms": [[...], ...],
// "doors": [{"opening": [...], "from": i, "to": j (-1: the corridor)}], "furniture": [{"kind",
// "box"}]}: what scripts/rooms_visited.py reads to say which room each agent was in.
nlohmann::json HousePlanToJson(const HousePlan& plan);

}  // namespace scenic
