// The built-in house (geometry/scenes.h): a floor plan drawn from a seed, then its mesh.
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>

#include "geometry/scenes.h"

namespace scenic {
namespace {

// Uniform in [a, b) from the generator's raw bits: the standard library's distributions differ
// between implementations, and a scene must be the same on every machine.
double Uniform(std::mt19937_64* rng, double a, double b) { return a + (b - a) * double((*rng)() >> 11) * 0x1.0p-53; }
int UniformInt(std::mt19937_64* rng, int lo, int hi) { return lo + int((*rng)() % std::uint64_t(hi - lo + 1)); }

AlignedBox Box(double x0, double y0, double z0, double x1, double y1, double z1) { return {{x0, y0, z0}, {x1, y1, z1}}; }

// The gap between two boxes' footprints (0 when they overlap in x and y).
double FootprintGap(const AlignedBox& a, const AlignedBox& b) {
  const double dx = std::max({0.0, a.min.x() - b.max.x(), b.min.x() - a.max.x()});
  const double dy = std::max({0.0, a.min.y() - b.max.y(), b.min.y() - a.max.y()});
  return std::hypot(dx, dy);
}

bool FootprintsOverlap(const AlignedBox& a, const AlignedBox& b) {
  return a.min.x() < b.max.x() && b.min.x() < a.max.x() && a.min.y() < b.max.y() && b.min.y() < a.max.y();
}

// Where furniture may not stand: in front of a door, 1.5 m deep on both sides of the wall and
// 0.5 m beside the opening (a robot of 0.25 m clearance passes and turns there).
AlignedBox DoorKeepOut(const HouseDoor& door) {
  AlignedBox zone = door.opening;
  const bool wall_along_x = door.opening.max.x() - door.opening.min.x() > door.opening.max.y() - door.opening.min.y();
  const Eigen::Vector3d grow = wall_along_x ? Eigen::Vector3d(0.5, 1.5, 0) : Eigen::Vector3d(1.5, 0.5, 0);
  zone.min -= grow;
  zone.max += grow;
  return zone;
}

// A random piece of furniture for `room`, or nothing when the drawn kind does not fit.
std::optional<HouseFurniture> DrawFurniture(const AlignedBox& room, double height, std::mt19937_64* rng) {
  static const char* kKinds[] = {"table", "shelf", "cabinet", "bed", "column", "bin"};
  HouseFurniture piece;
  piece.kind = kKinds[UniformInt(rng, 0, 5)];
  const double margin = 0.8, gap = 0.02;  // free-standing: from the walls; against a wall: from it
  if (piece.kind == "table" || piece.kind == "column" || piece.kind == "bin") {
    double w, d, h;
    if (piece.kind == "table") {
      w = Uniform(rng, 1.0, 1.6), d = Uniform(rng, 0.6, 0.9), h = 0.74;
      if (UniformInt(rng, 0, 1)) std::swap(w, d);
    } else {
      const double r = piece.kind == "column" ? Uniform(rng, 0.15, 0.25) : Uniform(rng, 0.15, 0.22);
      w = d = 2 * r;
      h = piece.kind == "column" ? height : Uniform(rng, 0.45, 0.6);
    }
    const double x_span = room.max.x() - room.min.x() - 2 * margin - w, y_span = room.max.y() - room.min.y() - 2 * margin - d;
    if (x_span <= 0 || y_span <= 0) return std::nullopt;
    const double x = room.min.x() + margin + Uniform(rng, 0, x_span), y = room.min.y() + margin + Uniform(rng, 0, y_span);
    piece.box = Box(x, y, 0, x + w, y + d, h);
    return piece;
  }
  double w, d, h;  // along the wall, away from it, up
  if (piece.kind == "shelf") w = Uniform(rng, 0.8, 1.4), d = 0.35, h = 1.8;
  else if (piece.kind == "cabinet") w = Uniform(rng, 0.6, 1.0), d = Uniform(rng, 0.5, 0.8), h = Uniform(rng, 0.9, 1.3);
  else w = Uniform(rng, 1.9, 2.1), d = Uniform(rng, 0.9, 1.4), h = Uniform(rng, 0.45, 0.55);
  const int wall = UniformInt(rng, 0, 3);  // y = min, y = max, x = min, x = max
  const int along = wall < 2 ? 0 : 1, across = 1 - along;
  const double span = room.max(along) - room.min(along) - 2 * gap - w;
  if (span <= 0 || room.max(across) - room.min(across) < d + 2 * margin) return std::nullopt;
  const double start = room.min(along) + gap + Uniform(rng, 0, span);
  Eigen::Vector3d lo, hi;
  lo(along) = start, hi(along) = start + w;
  if (wall % 2 == 0) lo(across) = room.min(across) + gap, hi(across) = lo(across) + d;
  else hi(across) = room.max(across) - gap, lo(across) = hi(across) - d;
  lo.z() = 0, hi.z() = h;
  piece.box = {lo, hi};
  return piece;
}

void FurnishRoom(const HousePlan& plan, int room_index, std::mt19937_64* rng, std::vector<HouseFurniture>* out) {
  const AlignedBox& room = plan.rooms[std::size_t(room_index)];
  std::vector<AlignedBox> keep_out;
  for (const HouseDoor& door : plan.doors)
    if (door.from == room_index || door.to == room_index) keep_out.push_back(DoorKeepOut(door));
  const int wanted = UniformInt(rng, 2, 4);
  std::vector<HouseFurniture> placed;
  for (int attempt = 0; attempt < 60 && int(placed.size()) < wanted; ++attempt) {
    const std::optional<HouseFurniture> piece = DrawFurniture(room, plan.inner.z(), rng);
    if (!piece) continue;
    bool fits = true;
    for (const AlignedBox& zone : keep_out) fits &= !FootprintsOverlap(piece->box, zone);
    for (const HouseFurniture& other : placed) fits &= FootprintGap(piece->box, other.box) >= 0.8;
    if (fits) placed.push_back(*piece);
  }
  out->insert(out->end(), placed.begin(), placed.end());
}

// One side of the corridor: `count` rooms across the house's length between y0 and y1, and their
// doors (to the corridor through the wall at y = door_wall_y0..door_wall_y1, and between
// neighbours through the partitions).
void AddSide(HousePlan* plan, int count, double y0, double y1, double door_wall_y0, double door_wall_y1,
             std::mt19937_64* rng) {
  const double length = plan->inner.x(), half_wall = plan->wall / 2, half_door = HousePlan::kDoorWidth / 2;
  std::vector<double> cuts = {0};
  for (int k = 1; k < count; ++k) cuts.push_back(length * k / count + Uniform(rng, -0.6, 0.6));
  cuts.push_back(length);
  const int first = int(plan->rooms.size());
  for (int k = 0; k < count; ++k) {
    const double x0 = cuts[std::size_t(k)] + (k > 0 ? half_wall : 0), x1 = cuts[std::size_t(k) + 1] - (k + 1 < count ? half_wall : 0);
    plan->rooms.push_back(Box(x0, y0, 0, x1, y1, plan->inner.z()));
    const double cx = Uniform(rng, x0 + 0.3 + half_door, x1 - 0.3 - half_door);
    plan->doors.push_back({Box(cx - half_door, door_wall_y0, 0, cx + half_door, door_wall_y1, HousePlan::kDoorHeight),
                           first + k, HousePlan::kCorridor});
  }
  for (int k = 0; k + 1 < count; ++k) {
    if (UniformInt(rng, 0, 1) == 0) continue;
    const double x = cuts[std::size_t(k) + 1], cy = Uniform(rng, y0 + 0.75 + half_door, y1 - 0.75 - half_door);
    plan->doors.push_back({Box(x - half_wall, cy - half_door, 0, x + half_wall, cy + half_door, HousePlan::kDoorHeight),
                           first + k, first + k + 1});
  }
}

// A wall box less the door openings through it (a lintel above each), appended to `mesh`.
void AddWall(const AlignedBox& wall, const std::vector<HouseDoor>& doors, TriangleMesh* mesh) {
  const int axis = wall.max.x() - wall.min.x() >= wall.max.y() - wall.min.y() ? 0 : 1;
  std::vector<AlignedBox> openings;
  for (const HouseDoor& door : doors) {
    const AlignedBox& o = door.opening;
    const int other = 1 - axis;
    if (o.min(other) <= wall.min(other) + 1e-9 && o.max(other) >= wall.max(other) - 1e-9 && o.min(axis) < wall.max(axis) &&
        o.max(axis) > wall.min(axis))
      openings.push_back(o);
  }
  std::sort(openings.begin(), openings.end(), [axis](const AlignedBox& a, const AlignedBox& b) { return a.min(axis) < b.min(axis); });
  double cursor = wall.min(axis);
  auto piece = [&](double from, double to, double z0) {
    if (to - from < 1e-9) return;
    Eigen::Vector3d lo = wall.min, hi = wall.max;
    lo(axis) = from, hi(axis) = to, lo.z() = z0;
    mesh->Append(MakeBox(lo, hi));
  };
  for (const AlignedBox& o : openings) {
    piece(cursor, o.min(axis), wall.min.z());
    piece(o.min(axis), o.max(axis), o.max.z());  // the lintel
    cursor = o.max(axis);
  }
  piece(cursor, wall.max(axis), wall.min.z());
}

void AddFurniture(const HouseFurniture& piece, TriangleMesh* mesh) {
  const AlignedBox& b = piece.box;
  const Eigen::Vector3d size = b.max - b.min;
  if (piece.kind == "table") {
    mesh->Append(MakeBox({b.min.x(), b.min.y(), b.max.z() - 0.04}, b.max));
    for (double x : {b.min.x() + 0.03, b.max.x() - 0.08})
      for (double y : {b.min.y() + 0.03, b.max.y() - 0.08}) mesh->Append(MakeBox({x, y, 0}, {x + 0.05, y + 0.05, b.max.z() - 0.04}));
  } else if (piece.kind == "shelf") {
    const int along = size.x() >= size.y() ? 0 : 1;
    Eigen::Vector3d side_hi = b.max;
    side_hi(along) = b.min(along) + 0.03;
    mesh->Append(MakeBox(b.min, side_hi));
    Eigen::Vector3d side_lo = b.min;
    side_lo(along) = b.max(along) - 0.03;
    mesh->Append(MakeBox(side_lo, b.max));
    for (double z : {0.1, 0.6, 1.1, 1.6}) {
      Eigen::Vector3d lo = b.min, hi = b.max;
      lo(along) += 0.03, hi(along) -= 0.03, lo.z() = z, hi.z() = z + 0.025;
      mesh->Append(MakeBox(lo, hi));
    }
  } else if (piece.kind == "column" || piece.kind == "bin") {
    const Eigen::Vector3d centre = 0.5 * (b.min + b.max);
    mesh->Append(MakeCylinder({centre.x(), centre.y(), b.min.z()}, 0.5 * size.x(), size.z(), 32));
  } else {  // cabinet, bed
    mesh->Append(MakeBox(b.min, b.max));
  }
}

}  // namespace

HousePlan MakeHousePlan(std::uint64_t seed) {
  if (seed == 0) throw std::invalid_argument("MakeHousePlan: the seed must be >= 1");
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 41);
  HousePlan plan;
  const double corridor_width = 1.4, w = plan.wall;
  const double c = 6.8 + Uniform(&rng, -0.6, 0.6);  // the corridor's south side
  plan.corridor = Box(0, c, 0, plan.inner.x(), c + corridor_width, plan.inner.z());
  const int south = UniformInt(&rng, 3, 5), north = UniformInt(&rng, 3, 5);
  AddSide(&plan, south, 0, c - w, c - w, c, &rng);
  AddSide(&plan, north, c + corridor_width + w, plan.inner.y(), c + corridor_width, c + corridor_width + w, &rng);
  for (int r = 0; r < int(plan.rooms.size()); ++r) FurnishRoom(plan, r, &rng, &plan.furniture);
  return plan;
}

TriangleMesh MakeHouseMesh(const HousePlan& plan) {
  TriangleMesh mesh = MakeClosedRoom(plan.inner, plan.wall);
  const double z = plan.inner.z();
  // The corridor's two walls, then the partitions between neighbouring rooms (from the rooms'
  // sides: every room side not on an outer wall).
  AddWall(Box(0, plan.corridor.min.y() - plan.wall, 0, plan.inner.x(), plan.corridor.min.y(), z), plan.doors, &mesh);
  AddWall(Box(0, plan.corridor.max.y(), 0, plan.inner.x(), plan.corridor.max.y() + plan.wall, z), plan.doors, &mesh);
  for (const AlignedBox& room : plan.rooms)
    if (room.max.x() < plan.inner.x() - 1e-9)
      AddWall(Box(room.max.x(), room.min.y(), 0, room.max.x() + plan.wall, room.max.y(), z), plan.doors, &mesh);
  for (const HouseFurniture& piece : plan.furniture) AddFurniture(piece, &mesh);
  return mesh;
}

TriangleMesh MakeHouseScene(std::uint64_t seed) { return MakeHouseMesh(MakeHousePlan(seed)); }

const std::vector<BuiltInScene>& BuiltInScenes() {
  static const std::vector<BuiltInScene> scenes = {
      {kDefaultScene, "a furnished room of 6 x 5 x 2.7 m", MakeDefaultRoom},
      {"gallery", "a hall of 8 x 4 x 3 m split by two partition walls with openings", MakeGalleryScene},
      {"house", "a house of 20 x 15 x 3 m, 6-10 rooms off a corridor (house:SEED: other layouts)", [] { return MakeHouseScene(1); }},
  };
  return scenes;
}

const std::vector<std::string>& BuiltInSceneNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const BuiltInScene& scene : BuiltInScenes()) n.push_back(scene.name);
    return n;
  }();
  return names;
}

std::optional<std::uint64_t> HouseSceneSeed(const std::string& name) {
  if (name == "house") return 1;
  if (name.rfind("house:", 0) != 0 || name.size() == 6 || name.size() > 6 + 18) return std::nullopt;
  std::uint64_t seed = 0;
  for (std::size_t i = 6; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    seed = seed * 10 + std::uint64_t(name[i] - '0');
  }
  if (seed == 0) return std::nullopt;
  return seed;
}

std::string BuiltInSceneList() {
  std::string list;
  for (const std::string& name : BuiltInSceneNames()) list += name + ", ";
  return list + "house:SEED";
}

namespace {

const BuiltInScene* FindBuiltInScene(const std::string& name) {
  for (const BuiltInScene& scene : BuiltInScenes())
    if (scene.name == name) return &scene;
  return nullptr;
}

}  // namespace

bool IsBuiltInScene(const std::string& name) { return FindBuiltInScene(name) || HouseSceneSeed(name).has_value(); }

TriangleMesh MakeBuiltInScene(const std::string& name) {
  if (const BuiltInScene* scene = FindBuiltInScene(name)) return scene->make();
  if (const std::optional<std::uint64_t> seed = HouseSceneSeed(name)) return MakeHouseScene(*seed);
  throw std::invalid_argument("unknown built-in scene '" + name + "' (" + BuiltInSceneList() + " with SEED >= 1)");
}

}  // namespace scenic
