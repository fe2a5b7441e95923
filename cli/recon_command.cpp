// `scenic recon --pair PAIR.json --out POINTS.ply [--map MAP] [--matcher auto|dis|sgbm|both|sweep]`
// PAIR.json: {"camera": {...}, "left": {"image": "path", "pose": {...}}, "right": {...}}, image
// paths relative to the JSON file. Writes a PLY (binary little endian) with vertex properties
// x y z cxx cxy cxz cyy cyz czz (float) and prints the report. With --map, the points are also
// integrated into MAP (created if missing), carving from both camera centres. Everything is read
// and checked first; outputs are written to temporary files and renamed.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/args.h"
#include "cli/commands.h"
#include "geometry/file_io.h"
#include "io/json_io.h"
#include "recon/pair_reconstruction.h"

namespace scenic::cli {
namespace {

GrayImage ReadImage(const std::filesystem::path& path, const std::string& field) {
  if (!std::filesystem::is_regular_file(path)) throw std::invalid_argument(field + ": no such image " + path.string());
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw std::invalid_argument(field + ": cannot read image " + path.string());
  GrayImage gray{image.cols, image.rows, std::vector<std::uint8_t>(std::size_t(image.cols) * std::size_t(image.rows))};
  for (int v = 0; v < image.rows; ++v) std::memcpy(&gray.pixels[std::size_t(v) * std::size_t(image.cols)], image.ptr(v), std::size_t(image.cols));
  return gray;
}

void WritePly(const ReconstructionResult& result, const std::filesystem::path& path) {
  PlyPointSet set;
  set.points = result.points;
  const char* names[6] = {"cxx", "cxy", "cxz", "cyy", "cyz", "czz"};
  const int rows[6] = {0, 0, 0, 1, 1, 2}, cols[6] = {0, 1, 2, 1, 2, 2};
  for (int k = 0; k < 6; ++k) {
    std::vector<float> values(result.points.size());
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = float(result.covariances[i](rows[k], cols[k]));
    set.scalars.emplace_back(names[k], std::move(values));
  }
  SavePly(set, path);
}

}  // namespace

int RunRecon(const std::vector<std::string>& args) {
  std::string pair_path, out_path, map_path;
  ReconstructionOptions options;
  std::vector<Option> table = {
      {"pair", "PAIR.json", "the pair: its two images, their poses and the camera", SetText(&pair_path)},
      {"out", "POINTS.ply", "the points with their covariances", SetText(&out_path)},
      {"map", "MAP", "also integrate the points into this map file (created if missing)", SetText(&map_path)},
      {"matcher", "auto|dis|sgbm|both|sweep",
       "DIS optical flow, the rectified semi-global matcher, both (a pixel both match keeps the match only if they "
       "agree), the plane sweep (any relative pose), or auto (chosen by the pair's geometry; the report says which ran "
       "and why)",
       [&options](const std::string& v) { options.matcher = ParseMatcher(v); },
       [&options] { return ToString(options.matcher); }},
  };
  if (!ParseArguments(table, "recon", args)) {
    std::cout << "usage: scenic recon --pair PAIR.json --out POINTS.ply [--map MAP] [--matcher auto|dis|sgbm|both|sweep]\n";
    PrintOptions(std::cout, table);
    return 0;
  }
  if (pair_path.empty()) throw std::invalid_argument("--pair is required");
  if (out_path.empty()) throw std::invalid_argument("--out is required");
  const nlohmann::json pair = ReadJsonFile(pair_path);
  const std::filesystem::path base = std::filesystem::path(pair_path).parent_path();
  auto member = [&](const nlohmann::json& json, const char* name, const std::string& where) -> const nlohmann::json& {
    if (!json.is_object() || !json.contains(name)) throw std::invalid_argument(where + ": missing field \"" + name + "\"");
    return json.at(name);
  };
  const PinholeCamera camera = CameraFromJson(member(pair, "camera", pair_path), pair_path + ": camera");
  GrayImage images[2];
  Pose poses[2];
  const char* sides[2] = {"left", "right"};
  for (int s = 0; s < 2; ++s) {
    const std::string where = pair_path + ": " + sides[s];
    const nlohmann::json& view = member(pair, sides[s], pair_path);
    const nlohmann::json& image = member(view, "image", where);
    if (!image.is_string()) throw std::invalid_argument(where + ": field \"image\" must be a path");
    images[s] = ReadImage(base / image.get<std::string>(), where + ".image");
    poses[s] = PoseFromJson(member(view, "pose", where), where + ".pose");
  }
  if (images[0].width != images[1].width || images[0].height != images[1].height)
    throw std::invalid_argument(pair_path + ": left and right images differ in size");
  if (images[0].width != camera.width || images[0].height != camera.height)
    throw std::invalid_argument(pair_path + ": camera width/height differ from the images' size");
  VoxelMap map;
  if (!map_path.empty() && std::filesystem::exists(map_path)) map.Load(map_path);

  const ReconstructionResult result = ReconstructPair(images[0], images[1], poses[0], poses[1], camera, options);
  std::cout << result.report.ToString() << "\n";
  WritePly(result, out_path);
  std::cout << "wrote " << out_path << " (" << result.points.size() << " points)\n";
  if (!map_path.empty()) {
    const IntegrationReport report = IntegrateReconstruction(&map, result, poses[0], poses[1]);
    map.Save(map_path);
    std::cout << "integrated into " << map_path << ": " << report.state_changes.size() << " voxels changed state, "
              << map.NumOccupied() << " occupied voxels, " << map.NumPoints() << " points\n";
  }
  return 0;
}

}  // namespace scenic::cli
