// `scenic render --scene MESH --camera CAMERA.json --pose POSE.json --out IMAGE.png
//                [--depth DEPTH.tiff] [--scale S] [--up y|z] [--seed N]`
// Renders what a simulated camera sees: a built-in scene (geometry/scenes.h) or a mesh file;
// without --scene, the built-in room. Files are written
// to a temporary name and renamed, so a failure leaves nothing behind.
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/args.h"
#include "cli/commands.h"
#include "io/json_io.h"
#include "geometry/scenes.h"
#include "raycast/renderer.h"

namespace scenic::cli {
namespace {

void WriteImageAtomically(const cv::Mat& image, const std::filesystem::path& path) {
  const std::string extension = path.extension().string();
  const std::filesystem::path temporary =
      path.parent_path() / (path.stem().string() + ".tmp-" + std::to_string(::getpid()) + extension);
  bool ok = false;
  try {
    ok = cv::imwrite(temporary.string(), image);
  } catch (const cv::Exception& e) {
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot write " + path.string() + ": " + e.what());
  }
  if (!ok) {
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot write " + path.string() + " (unsupported extension or unwritable place)");
  }
  std::filesystem::rename(temporary, path);
}

}  // namespace

int RunRender(const std::vector<std::string>& args) {
  std::string scene_path = kDefaultScene, camera_path, pose_path, out_path, depth_path;
  MeshLoadOptions mesh_options;
  RenderOptions render_options;
  std::vector<Option> table = {
      {"scene", "NAME|MESH", "a built-in scene (" + BuiltInSceneList() + ") or an OBJ/PLY/OFF file", SetText(&scene_path),
       Show(&scene_path)},
      {"camera", "CAMERA.json", "the camera's intrinsics", SetText(&camera_path)},
      {"pose", "POSE.json", "the camera's pose", SetText(&pose_path)},
      {"out", "IMAGE.png", "the rendered image", SetText(&out_path)},
      {"depth", "DEPTH.tiff", "also the depth along the optical axis, float metres", SetText(&depth_path)},
      {"scale", "S", "scale of a --scene mesh", SetNumber(&mesh_options.scale), Show(&mesh_options.scale)},
      {"up", "y|z", "up axis of a --scene mesh", [&mesh_options](const std::string& v) { mesh_options.up = v.size() == 1 ? v[0] : '?'; },
       [&mesh_options] { return std::string(1, mesh_options.up); }},
      {"seed", "N", "the texture's seed", SetCount(&render_options.texture_seed), Show(&render_options.texture_seed)},
  };
  if (!ParseArguments(table, "render", args)) {
    std::cout << "usage: scenic render [--scene NAME|MESH] --camera CAMERA.json --pose POSE.json --out IMAGE.png\n"
                 "                     [--depth DEPTH.tiff] [--scale S] [--up y|z] [--seed N]\n";
    PrintOptions(std::cout, table);
    return 0;
  }
  if (camera_path.empty()) throw std::invalid_argument("--camera is required");
  if (pose_path.empty()) throw std::invalid_argument("--pose is required");
  if (out_path.empty()) throw std::invalid_argument("--out is required");
  // Everything is read and checked before anything is written.
  const PinholeCamera camera = CameraFromJson(ReadJsonFile(camera_path), camera_path);
  const Pose pose = PoseFromJson(ReadJsonFile(pose_path), pose_path);
  const TriangleMesh mesh = IsBuiltInScene(scene_path) ? MakeBuiltInScene(scene_path) : LoadMesh(scene_path, mesh_options);
  const EmbreeDevice device;
  const MeshScene scene(device, mesh);
  const RenderedImage image = Render(scene, pose, camera, render_options);
  const cv::Mat gray(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.gray.data()));
  WriteImageAtomically(gray, out_path);
  std::cout << "wrote " << out_path << " (" << image.width << " x " << image.height << ")\n";
  if (!depth_path.empty()) {
    const cv::Mat depth(image.height, image.width, CV_32FC1, const_cast<float*>(image.depth.data()));
    WriteImageAtomically(depth, depth_path);
    std::cout << "wrote " << depth_path << " (float depth in metres, 0 = no surface in range)\n";
  }
  return 0;
}

}  // namespace scenic::cli
