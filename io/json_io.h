// The JSON adapters the command line and the server share (the only JSON below them): cameras
// and poses as users write them. Every error names the file and the field.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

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

}  // namespace scenic
