#include "io/json_io.h"

#include <cmath>
#include <fstream>
#include <stdexcept>

namespace scenic {
namespace {

double Number(const nlohmann::json& json, const char* field, const std::string& where) {
  if (!json.is_object() || !json.contains(field)) throw std::invalid_argument(where + ": missing field \"" + field + "\"");
  const nlohmann::json& value = json.at(field);
  if (!value.is_number()) throw std::invalid_argument(where + ": field \"" + field + "\" must be a number");
  const double number = value.get<double>();
  if (!std::isfinite(number)) throw std::invalid_argument(where + ": field \"" + field + "\" must be finite");
  return number;
}

int Integer(const nlohmann::json& json, const char* field, const std::string& where) {
  const double number = Number(json, field, where);
  if (number != std::floor(number) || number < 1 || number > 100000)
    throw std::invalid_argument(where + ": field \"" + field + "\" must be a positive integer");
  return int(number);
}

std::vector<double> Array(const nlohmann::json& json, const char* field, std::size_t size, const std::string& where) {
  if (!json.is_object() || !json.contains(field)) throw std::invalid_argument(where + ": missing field \"" + field + "\"");
  const nlohmann::json& value = json.at(field);
  if (!value.is_array() || value.size() != size)
    throw std::invalid_argument(where + ": field \"" + field + "\" must be an array of " + std::to_string(size) + " numbers");
  std::vector<double> numbers;
  for (const auto& v : value) {
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw std::invalid_argument(where + ": field \"" + field + "\" must hold finite numbers");
    numbers.push_back(v.get<double>());
  }
  return numbers;
}

}  // namespace

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path.string() + ": malformed JSON: " + e.what());
  }
}

PinholeCamera CameraFromJson(const nlohmann::json& json, const std::string& where) {
  PinholeCamera camera;
  camera.fx = Number(json, "fx", where);
  camera.fy = Number(json, "fy", where);
  camera.cx = Number(json, "cx", where);
  camera.cy = Number(json, "cy", where);
  camera.width = Integer(json, "width", where);
  camera.height = Integer(json, "height", where);
  camera.near = Number(json, "near", where);
  camera.far = Number(json, "far", where);
  try {
    camera.Check();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
  return camera;
}

Pose PoseFromJson(const nlohmann::json& json, const std::string& where) {
  const std::vector<double> p = Array(json, "position", 3, where);
  const std::vector<double> q = Array(json, "quaternion", 4, where);
  try {
    return Pose::FromPositionQuaternion({p[0], p[1], p[2]}, q[0], q[1], q[2], q[3]);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": field \"quaternion\": " + e.what());
  }
}

nlohmann::json PoseToJson(const Pose& pose) {
  const Eigen::Quaterniond& q = pose.rotation;
  return {{"position", {pose.position.x(), pose.position.y(), pose.position.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

nlohmann::json HousePlanToJson(const HousePlan& plan) {
  auto box = [](const AlignedBox& b) {
    return nlohmann::json::array({b.min.x(), b.min.y(), b.min.z(), b.max.x(), b.max.y(), b.max.z()});
  };
  nlohmann::json rooms = nlohmann::json::array(), doors = nlohmann::json::array(), furniture = nlohmann::json::array();
  for (const AlignedBox& r : plan.rooms) rooms.push_back(box(r));
  for (const HouseDoor& d : plan.doors) doors.push_back({{"opening", box(d.opening)}, {"from", d.from}, {"to", d.to}});
  for (const HouseFurniture& f : plan.furniture) furniture.push_back({{"kind", f.kind}, {"box", box(f.box)}});
  return {{"corridor", box(plan.corridor)}, {"rooms", rooms}, {"doors", doors}, {"furniture", furniture}};
}

}  // namespace scenic
