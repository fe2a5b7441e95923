// Built-in synthetic scenes (metres, Z up).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "geometry/mesh.h"
#include "geometry/types.h"

namespace scenic {

// An empty closed room: floor, ceiling and four walls as slabs `wall` thick (outward-facing
// boxes), the inner corner at the origin, `inner` its inner size.
TriangleMesh MakeClosedRoom(const Eigen::Vector3d& inner, double wall);

// A furnished room of 6 x 5 x 2.7 m with its floor corner at the origin: floor, walls and
// ceiling as 10 cm slabs, plus a table with legs, a shelf with boards, a cabinet, a pillar and a
// thin pole and a round bin, placed so that some surfaces are hidden from the middle of the room.
TriangleMesh MakeDefaultRoom();

// A second scene with a different layout, for checking that results are not tied to the room: a
// hall of 8 x 4 x 3 m split by two partition walls with openings, with a round column, a bench,
// a display case on legs and a low plinth, corner at the origin.
TriangleMesh MakeGalleryScene();

// ---- the house: a multi-room scene at the scale the field's peers explore ----------------------

// One piece of the house's furniture: its kind (table, shelf, cabinet, bed, column, bin) and the
// box it fills (a table's legs and top, a shelf's sides and boards, ... stay inside it).
struct HouseFurniture {
  std::string kind;
  AlignedBox box;
};

// A door opening: the hole through a wall, from the floor to the lintel, joining two spaces
// (room indices; HousePlan::kCorridor for the corridor).
struct HouseDoor {
  AlignedBox opening;
  int from = 0, to = 0;
};

// The floor plan of a house: a corridor across the whole length with rooms on both sides, each
// room's inner box floor to ceiling, the doors and the furniture. Metres, the inner corner of the
// outer walls at the origin, Z up.
struct HousePlan {
  static constexpr int kCorridor = -1;
  static constexpr double kDoorWidth = 0.9, kDoorHeight = 2.1;
  Eigen::Vector3d inner = {20.0, 15.0, 3.0};  // inside the outer walls
  double wall = 0.1;                          // every wall, floor and ceiling slab
  AlignedBox corridor;
  std::vector<AlignedBox> rooms;
  std::vector<HouseDoor> doors;  // every room has one to the corridor; some join neighbours too
  std::vector<HouseFurniture> furniture;
};

// The plan for a seed: 3-5 rooms on each side of a 1.4 m corridor (6-10 in all), room widths and
// the corridor's position varied, a door of kDoorWidth from every room to the corridor and, at
// random, between neighbours; 2-4 pieces of furniture per room, kept 0.8 m from each other, 1.5 m
// clear in front of every door, and either against a wall or 0.8 m from it, so that the free space
// stays one component. Deterministic for the seed (std::mt19937_64, no library distributions).
HousePlan MakeHousePlan(std::uint64_t seed);

// The plan as a closed mesh: outer shell with floor and ceiling, corridor and partition walls cut
// by the doors (a lintel above each), and the furniture.
TriangleMesh MakeHouseMesh(const HousePlan& plan);

// MakeHouseMesh(MakeHousePlan(seed)): about 20 x 15 x 3 m. Textured like every scene by the
// renderer's procedural texture.
TriangleMesh MakeHouseScene(std::uint64_t seed = 1);

// ---- the registry of built-in scenes: one list for the CLI, the sweep and the stereo grid -------

struct BuiltInScene {
  std::string name;
  std::string description;  // one line, for --help and the docs
  std::function<TriangleMesh()> make;
};
// The scene a command uses when none is named (the experiment, a study's run, the renderer).
inline constexpr const char* kDefaultScene = "room";
// room (the default), gallery, house; house:SEED gives other layouts of the house (HouseSceneSeed).
const std::vector<BuiltInScene>& BuiltInScenes();
// Their names, in that order.
const std::vector<std::string>& BuiltInSceneNames();
// Whether `name` is a built-in scene (one of BuiltInSceneNames, or house:SEED with SEED >= 1).
bool IsBuiltInScene(const std::string& name);
// The choices as a user reads them: "room, gallery, house, house:SEED".
std::string BuiltInSceneList();
// The house's seed of a built-in name: 1 for "house", SEED for "house:SEED"; nullopt otherwise.
std::optional<std::uint64_t> HouseSceneSeed(const std::string& name);
// The built-in scene of that name. Throws std::invalid_argument naming the choices otherwise.
TriangleMesh MakeBuiltInScene(const std::string& name);

}  // namespace scenic
