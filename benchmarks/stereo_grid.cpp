// The stereo grid (issue 13): rendered pairs of the built-in room and gallery over a fixed grid
// of baseline x vergence x surface depth, each reconstructed by every matcher (DIS, the rectified
// path, both, the plane sweep and the automatic choice), scored against the mesh. Machine-readable output:
//   OUT/stereo_grid.csv   one row per pair and matcher, with the pair's poses (left_pose,
//                         right_pose: "x y z qw qx qy qz") to rebuild it elsewhere, and what its
//                         windows score on the true planes (MeasureTruePlaneWindows: windows,
//                         passing, median ZNCC, median scale change between the views)
//   OUT/stereo_grid.json  per cell and matcher: medians and rates, and the targets checked
// Plot with scripts/plot_stereo_grid.py OUT.
//
// A pair: a left pose of the scene's dataset whose central ray meets a surface at the cell's depth
// d (within 15 %); the right camera b metres along the left image's x axis, turned by the cell's
// vergence about its own y axis towards the left view's axis, then by a random offset (yaw 0-25,
// pitch 0-10, roll 0-10 degrees, random signs). Vergence is therefore the turn before the offset;
// the CSV also gives the angle between the two optical axes as rendered. The automatic matcher is
// not run again where ChooseMatcher names a matcher already run (it is deterministic), except when
// its run may differ: the sweep's second try where "both" keeps little (below).
// --geometry along puts the baseline along the view instead (FindAlongPair).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiment/dataset.h"
#include "geometry/metrics.h"
#include "geometry/scenes.h"
#include "raycast/renderer.h"
#include "recon/covisibility.h"
#include "recon/pair_reconstruction.h"
#include "recon/photometric.h"

namespace scenic {
namespace {

const double kBaselines[] = {0.05, 0.15, 0.3, 0.6, 1.0, 1.5};
const double kVergences[] = {0, 10, 20, 30, 45};
const double kDepths[] = {1.2, 2.0, 3.5};
const std::vector<std::string> kMatchers = {"dis", "sgbm", "both", "sweep", "auto"};
constexpr double kGross = 0.05;  // metres from the surface

// Where a gross error's left pixel lies, first rule that applies: the right camera does not see
// its surface point (not co-visible); within 4 px of a depth edge of the left view (rendered depth
// jumps by > 10 %); on weak texture (gradient under 2x the matcher's threshold); elsewhere.
struct GrossCauses {
  std::size_t not_covisible = 0, depth_edge = 0, weak_texture = 0, elsewhere = 0;
};

struct Views {
  DepthImage left_depth, right_depth;
  std::vector<float> gradient;  // left image, Sobel / 8 magnitude
};

bool NearDepthEdge(const DepthImage& depth, int u, int v, int radius) {
  const float centre = depth.At(u, v);
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) {
      const int x = u + du, y = v + dv;
      if (x < 0 || y < 0 || x >= depth.width || y >= depth.height) continue;
      const float d = depth.At(x, y);
      if (!(d > 0) || std::abs(d - centre) > 0.1f * centre) return true;
    }
  return false;
}

struct Scored {
  GrossCauses causes;
  double searched_min = 0, searched_max = 0;  // the rectified path's disparity range (0, 0: not run)
  int sweep_planes = 0;                        // the plane sweep's planes and spacing (0: not run)
  double sweep_step = 0;
  std::size_t points = 0;
  double recall = 0, median_relative_error = NAN, gross_rate = 0, confident_gross_rate = 0, seconds = 0;
  std::string matcher_ran;
  ReconstructionReport report;  // its rejection counters go to the CSV: which rule a pair's missing points fell to
};

// Each point against the mesh: its distance along the left camera's ray to the first surface
// (relative error), its distance to the mesh (gross beyond 5 cm), and for gross points the error
// along the ray in units of the covariance's standard deviation along it.
Scored Score(const ReconstructionResult& result, const Covisibility& covisible, const MeshSurface& surface,
             const Pose& left, const Pose& right, const PinholeCamera& camera, const Views& views) {
  Scored s;
  s.points = result.points.size();
  s.recall = covisible.Recall(result.report);
  s.seconds = result.report.seconds_matching + result.report.seconds_triangulation;
  s.matcher_ran = result.report.matcher;
  s.searched_min = result.report.min_disparity;
  s.searched_max = result.report.max_disparity;
  s.sweep_planes = result.report.sweep_planes;
  s.sweep_step = result.report.sweep_plane_step;
  s.report = result.report;
  std::vector<double> relative;
  std::size_t gross = 0, confident = 0;
  for (std::size_t i = 0; i < result.points.size(); ++i) {
    const Eigen::Vector3d& p = result.points[i];
    const Eigen::Vector3d ray = (p - left.position).normalized();
    const double range = (p - left.position).norm();
    const auto truth = surface.CastRay(left.position, ray, 50.0);
    if (truth) relative.push_back(std::abs(range - *truth) / *truth);
    if (surface.Distance(p) <= kGross) continue;
    ++gross;
    const Eigen::Vector2d px = camera.Project(left.WorldToCamera(p));
    const int u = std::clamp(int(std::lround(px.x())), 0, camera.width - 1), v = std::clamp(int(std::lround(px.y())), 0, camera.height - 1);
    if (!IsCovisible(views.left_depth, views.right_depth, left, right, camera, u, v)) ++s.causes.not_covisible;
    else if (NearDepthEdge(views.left_depth, u, v, 4)) ++s.causes.depth_edge;
    else if (views.gradient[std::size_t(v) * std::size_t(camera.width) + std::size_t(u)] < 2 * ReconstructionOptions{}.min_gradient) ++s.causes.weak_texture;
    else ++s.causes.elsewhere;
    const double sigma = std::sqrt(ray.dot(result.covariances[i] * ray));
    const double error = truth ? std::abs(range - *truth) : INFINITY;
    if (error > 4 * sigma) ++confident;
  }
  if (!relative.empty()) {
    std::nth_element(relative.begin(), relative.begin() + long(relative.size() / 2), relative.end());
    s.median_relative_error = relative[relative.size() / 2];
  }
  if (s.points) {
    s.gross_rate = double(gross) / double(s.points);
    s.confident_gross_rate = double(confident) / double(s.points);
  }
  return s;
}

Pose Turn(Pose pose, double yaw, double pitch, double roll) {
  pose.rotation = pose.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())) *
                  Eigen::Quaterniond(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX())) *
                  Eigen::Quaterniond(Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()));
  return pose;
}

// A pair for a cell, or false after many tries (the scene has no such view): a left pose of the
// dataset whose central ray meets a surface at `depth` (within 15 %), the right camera that
// `place` puts beside it (nullopt: try another left pose), then turned by a random offset (yaw
// 0-25, pitch 0-10, roll 0-10 degrees, random signs).
template <typename Place>
bool FindPairWith(const std::vector<Pose>& dataset, const MeshSurface& surface, double depth, std::mt19937_64& rng,
                  Place place, Pose* left, Pose* right) {
  const double d = M_PI / 180;
  std::uniform_int_distribution<std::size_t> pick(0, dataset.size() - 1);
  std::uniform_real_distribution<double> unit(0, 1);
  auto sign = [&] { return unit(rng) < 0.5 ? -1.0 : 1.0; };
  for (int attempt = 0; attempt < 20000; ++attempt) {
    const Pose candidate = dataset[pick(rng)];
    const auto hit = surface.CastRay(candidate.position, candidate.OpticalAxis(), 20.0);
    if (!hit || std::abs(*hit - depth) > 0.15 * depth) continue;
    const std::optional<Pose> placed = place(candidate, unit, sign);
    if (!placed) continue;
    *left = candidate;
    *right = Turn(*placed, sign() * 25 * d * unit(rng), sign() * 10 * d * unit(rng), sign() * 10 * d * unit(rng));
    return true;
  }
  return false;
}

// The baseline across the view (--geometry side): the right camera b metres along the left
// image's x axis, turned by the cell's vergence about its own y axis towards the left view's axis.
bool FindPair(const std::vector<Pose>& dataset, const MeshSurface& surface, double baseline, double vergence_degrees,
              double depth, std::mt19937_64& rng, Pose* left, Pose* right) {
  const auto place = [&](const Pose& candidate, auto&, auto&) -> std::optional<Pose> {
    const Eigen::Vector3d side = candidate.rotation * Eigen::Vector3d::UnitX();
    const Eigen::Vector3d position = candidate.position + baseline * side;
    if (surface.CastRay(candidate.position, side, baseline + 0.2) || surface.Distance(position) < 0.2) return std::nullopt;
    Pose turned = Turn(candidate, -vergence_degrees * M_PI / 180, 0, 0);  // towards the left view's axis
    turned.position = position;
    return turned;
  };
  return FindPairWith(dataset, surface, depth, rng, place, left, right);
}

// The baseline along the view (--geometry along; an epipole in or near the image, where the
// rectified path cannot serve): the right camera b metres from the left one along its optical axis
// turned by `off_axis_degrees` about a random axis across it, ahead of or behind it (random).
bool FindAlongPair(const std::vector<Pose>& dataset, const MeshSurface& surface, double baseline, double off_axis_degrees,
                   double depth, std::mt19937_64& rng, Pose* left, Pose* right) {
  const auto place = [&](const Pose& candidate, auto& unit, auto& sign) -> std::optional<Pose> {
    const double azimuth = 2 * M_PI * unit(rng);
    const Eigen::Vector3d across = candidate.rotation * Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0.0);
    const Eigen::Vector3d direction = sign() * (Eigen::AngleAxisd(off_axis_degrees * M_PI / 180, across) * candidate.OpticalAxis());
    const Eigen::Vector3d position = candidate.position + baseline * direction;
    if (surface.CastRay(candidate.position, direction, baseline + 0.2) || surface.Distance(position) < 0.2) return std::nullopt;
    Pose moved = candidate;
    moved.position = position;
    return moved;
  };
  return FindPairWith(dataset, surface, depth, rng, place, left, right);
}

struct Row {
  std::string scene;
  double baseline, vergence, depth;
  int pair;
  double axes_angle, covisible_fraction;
  double true_disparity_p5, true_disparity_p95;  // of co-visible grid pixels, rectified; NaN if not rectifiable
  TruePlaneWindows true_plane;                   // the best a window matcher could do (covisibility.h)
  std::string matcher;
  Scored scored;
  Pose left, right;  // to rebuild the pair (PoseColumns)
};

// A pose as "x y z qw qx qy qz" at full precision: a cell's pair rebuilt from the CSV renders
// the same images.
std::string PoseColumns(const Pose& pose) {
  std::ostringstream out;
  out.precision(17);
  out << pose.position.x() << " " << pose.position.y() << " " << pose.position.z() << " " << pose.rotation.w() << " "
      << pose.rotation.x() << " " << pose.rotation.y() << " " << pose.rotation.z();
  return out.str();
}

// The 5th and 95th percentile of the rectified disparities of the co-visible grid pixels, from the
// rendered depth: the range the rectified path has to find.
std::pair<double, double> TrueDisparities(const Views& views, const Pose& left, const Pose& right, const PinholeCamera& camera) {
  std::string reason;
  const auto r = RectifyPair(left, right, camera, &reason);
  if (!r) return {NAN, NAN};
  std::vector<double> d;
  const int stride = SamplingStride(camera, ReconstructionOptions{}.point_budget);
  for (int v = stride / 2; v < camera.height; v += stride)
    for (int u = stride / 2; u < camera.width; u += stride) {
      if (!IsCovisible(views.left_depth, views.right_depth, left, right, camera, u, v)) continue;
      const Eigen::Vector3d world = left.CameraToWorld(double(views.left_depth.At(u, v)) * camera.PixelToRay(u, v));
      const Eigen::Vector3d a = r->left_to_rectified * Eigen::Vector3d(u, v, 1.0);
      const Eigen::Vector2d q = camera.Project(right.WorldToCamera(world));
      const Eigen::Vector3d b = r->right_to_rectified * Eigen::Vector3d(q.x(), q.y(), 1.0);
      d.push_back(a.x() / a.z() - b.x() / b.z());
    }
  if (d.empty()) return {NAN, NAN};
  std::sort(d.begin(), d.end());
  return {d[d.size() / 20], d[d.size() - 1 - d.size() / 20]};
}

// What a grid run varies: pairs per cell, the seed of the pair geometry, the matchers, and the
// reconstruction options they run with (to measure a rule's effect on the same pairs).
struct GridOptions {
  int pairs_per_cell = 2;
  std::uint64_t seed = 1;
  std::vector<std::string> matchers = kMatchers;
  // "side": the baseline across the view, the vergence cells (FindPair); "along": the baseline
  // along it, the vergence column holding the baseline's angle off the optical axis (FindAlongPair).
  std::string geometry = "side";
  ReconstructionOptions reconstruction;
};

void RunScene(const std::string& name, const TriangleMesh& mesh, const GridOptions& grid, std::vector<Row>* rows) {
  const int pairs_per_cell = grid.pairs_per_cell;
  const EmbreeDevice device;
  const MeshScene scene(device, mesh);
  const MeshSurface surface(mesh);
  DatasetOptions dataset_options;
  dataset_options.poses = 8000;
  const std::vector<Pose> dataset = MakeDataset(mesh, surface, dataset_options);
  const PinholeCamera camera;
  std::mt19937_64 rng(grid.seed);
  int cell = 0;
  const int cells = int(std::size(kBaselines) * std::size(kVergences) * std::size(kDepths));
  for (const double depth : kDepths)
    for (const double baseline : kBaselines)
      for (const double vergence : kVergences) {
        std::cerr << "\r" << name << ": cell " << ++cell << " of " << cells << std::flush;
        for (int k = 0; k < pairs_per_cell; ++k) {
          Pose left, right;
          const bool found = grid.geometry == "along" ? FindAlongPair(dataset, surface, baseline, vergence, depth, rng, &left, &right)
                                                      : FindPair(dataset, surface, baseline, vergence, depth, rng, &left, &right);
          if (!found) continue;
          const RenderedImage a = Render(scene, left, camera), b = Render(scene, right, camera);
          const GrayImage ga{a.width, a.height, a.gray}, gb{b.width, b.height, b.gray};
          Views views{{a.width, a.height, a.depth}, {b.width, b.height, b.depth}, GradientMagnitude(ga)};
          const Covisibility covisible = MeasureCovisibility(views.left_depth, views.right_depth, ga, left, right, camera);
          const auto [p5, p95] = TrueDisparities(views, left, right, camera);
          const TruePlaneWindows true_plane =
              MeasureTruePlaneWindows(views.left_depth, views.right_depth, ga, gb, left, right, camera, grid.reconstruction);
          const double axes = std::acos(std::clamp(left.OpticalAxis().dot(right.OpticalAxis()), -1.0, 1.0)) * 180 / M_PI;
          std::map<std::string, Scored> by_matcher;
          const std::string chosen = ToString(ChooseMatcher(left, right, camera).matcher);
          for (const std::string& matcher : grid.matchers) {
            Scored scored;
            // Where "both" keeps under auto_retry_share of the budget, auto tries the sweep too.
            const bool reusable = by_matcher.count(chosen) &&
                                  (chosen != "both" || !AutoTriesTheSweep(grid.reconstruction, by_matcher.at(chosen).points));
            if (matcher == "auto" && reusable) {
              scored = by_matcher.at(chosen);
            } else {
              ReconstructionOptions options = grid.reconstruction;
              options.matcher = ParseMatcher(matcher);
              scored = Score(ReconstructPair(ga, gb, left, right, camera, options), covisible, surface, left, right, camera, views);
            }
            by_matcher[matcher] = scored;
            rows->push_back({name, baseline, vergence, depth, k, axes, covisible.Fraction(), p5, p95, true_plane, matcher, scored,
                             left, right});
          }
        }
      }
  std::cerr << "\n";
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

nlohmann::json Summarise(const std::vector<Row>& rows) {
  std::map<std::string, std::vector<const Row*>> cells;
  for (const Row& r : rows) {
    std::ostringstream key;
    key << r.scene << "|" << r.baseline << "|" << r.vergence << "|" << r.depth << "|" << r.matcher;
    cells[key.str()].push_back(&r);
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [key, list] : cells) {
    std::vector<double> points, recall, error, gross, confident, covisible, seconds, true_plane;
    for (const Row* r : list) {
      points.push_back(double(r->scored.points));
      recall.push_back(r->scored.recall);
      if (std::isfinite(r->scored.median_relative_error)) error.push_back(r->scored.median_relative_error);
      gross.push_back(r->scored.gross_rate);
      confident.push_back(r->scored.confident_gross_rate);
      covisible.push_back(r->covisible_fraction);
      seconds.push_back(r->scored.seconds);
      true_plane.push_back(r->true_plane.PassingShare());
    }
    const Row& r = *list.front();
    out.push_back({{"scene", r.scene}, {"baseline", r.baseline}, {"vergence", r.vergence}, {"depth", r.depth},
                   {"matcher", r.matcher}, {"pairs", list.size()}, {"points", Median(points)},
                   {"min_points", *std::min_element(points.begin(), points.end())}, {"recall", Median(recall)},
                   {"median_relative_error", Median(error)}, {"gross_rate", Median(gross)},
                   {"max_gross_rate", *std::max_element(gross.begin(), gross.end())},
                   {"confident_gross_rate", Median(confident)},
                   {"max_confident_gross_rate", *std::max_element(confident.begin(), confident.end())},
                   {"covisible_fraction", Median(covisible)}, {"seconds", Median(seconds)},
                   {"true_plane_passing_share", Median(true_plane)}});
  }
  return out;
}

// The CSV's rejection columns from a pair's report (the triangulation's rules summed; textured =
// sampled less the low-texture ones).
std::string RejectionColumns(const ReconstructionReport& r) {
  std::ostringstream out;
  out << r.pixels_sampled << "," << r.pixels_sampled - r.rejected_low_texture << "," << r.rejected_photometric << ","
      << r.rejected_ambiguous << "," << r.rejected_occlusion_edge << "," << r.rejected_forward_backward << ","
      << r.rejected_no_disparity << "," << r.rejected_out_of_image << "," << r.rejected_disagreement << ","
      << r.rejected_parallel + r.rejected_behind_camera + r.rejected_reprojection + r.rejected_small_angle +
             r.rejected_beyond_range;
  return out.str();
}

void WriteCsv(const std::vector<Row>& rows, const std::filesystem::path& path) {
  std::ofstream out(path.string() + ".tmp");
  out << "scene,baseline,vergence,depth,pair,axes_angle,covisible_fraction,matcher,matcher_ran,points,recall,"
         "median_relative_error,gross_rate,confident_gross_rate,seconds,gross_not_covisible,gross_depth_edge,"
         "gross_weak_texture,gross_elsewhere,true_disparity_p5,true_disparity_p95,searched_min,searched_max,sweep_planes,sweep_step,"
         "sampled,textured,rejected_photometric,rejected_ambiguous,rejected_occlusion_edge,rejected_consistency,"
         "rejected_range_end,rejected_out_of_image,rejected_disagreement,rejected_triangulation,sweep_families,"
         "left_pose,right_pose,true_plane_windows,true_plane_passing,true_plane_median_zncc,scale_change_median\n";
  for (const Row& r : rows)
    out << r.scene << "," << r.baseline << "," << r.vergence << "," << r.depth << "," << r.pair << "," << r.axes_angle
        << "," << r.covisible_fraction << "," << r.matcher << "," << r.scored.matcher_ran << "," << r.scored.points
        << "," << r.scored.recall << "," << r.scored.median_relative_error << "," << r.scored.gross_rate << ","
        << r.scored.confident_gross_rate << "," << r.scored.seconds << "," << r.scored.causes.not_covisible << ","
        << r.scored.causes.depth_edge << "," << r.scored.causes.weak_texture << "," << r.scored.causes.elsewhere << ","
        << r.true_disparity_p5 << "," << r.true_disparity_p95 << "," << r.scored.searched_min << "," << r.scored.searched_max << "," << r.scored.sweep_planes << "," << r.scored.sweep_step
        << "," << RejectionColumns(r.scored.report) << "," << r.scored.report.sweep_families << "," << PoseColumns(r.left)
        << "," << PoseColumns(r.right) << "," << r.true_plane.windows << "," << r.true_plane.passing << ","
        << r.true_plane.median_zncc << "," << r.true_plane.median_scale_change << "\n";
  out.close();
  std::filesystem::rename(path.string() + ".tmp", path);
}

}  // namespace
}  // namespace scenic

// "none" or unit normals "x,y,z;x,y,z" (PlaneSweepOptions::world_normals; normalised here).
std::vector<Eigen::Vector3d> ParseNormals(const std::string& value) {
  std::vector<Eigen::Vector3d> normals;
  if (value == "none") return normals;
  std::stringstream list(value);
  for (std::string item; std::getline(list, item, ';');) {
    Eigen::Vector3d n;
    char comma1 = 0, comma2 = 0;
    std::stringstream in(item);
    if (!(in >> n.x() >> comma1 >> n.y() >> comma2 >> n.z()) || comma1 != ',' || comma2 != ',' || !(n.norm() > 0))
      throw std::invalid_argument("--sweep-normals: \"" + item + "\" is not x,y,z");
    normals.push_back(n.normalized());
  }
  return normals;
}

int main(int argc, char** argv) {
  std::string out_dir = "stereo_grid";
  scenic::GridOptions grid;
  std::vector<std::string> scenes = {"room", "gallery"};
  try {
    for (int i = 1; i < argc; i += 2) {
      const std::string flag = argv[i];
      if (i + 1 >= argc) throw std::invalid_argument(flag + " needs a value");
      const std::string value = argv[i + 1];
      if (flag == "--out") out_dir = value;
      else if (flag == "--pairs") grid.pairs_per_cell = std::stoi(value);
      else if (flag == "--seed") grid.seed = std::stoull(value);
      else if (flag == "--scenes") scenes = value == "both" ? scenes : std::vector<std::string>{value};
      else if (flag == "--matchers") {
        grid.matchers.clear();
        std::stringstream list(value);
        for (std::string m; std::getline(list, m, ',');) grid.matchers.push_back(scenic::ToString(scenic::ParseMatcher(m)));
      } else if (flag == "--min-zncc") grid.reconstruction.min_zncc = std::stod(value);
      else if (flag == "--zncc-radius") grid.reconstruction.zncc_radius = std::stoi(value);
      else if (flag == "--occlusion-radius") grid.reconstruction.occlusion_edge_radius = std::stoi(value);
      else if (flag == "--unique-match") grid.reconstruction.require_unique_match = value == "on";
      else if (flag == "--min-rectified-share") grid.reconstruction.min_rectified_share = std::stod(value);
      else if (flag == "--geometry") grid.geometry = value;
      else if (flag == "--slant-radius") grid.reconstruction.sweep.slant_radius = std::stoi(value);
      else if (flag == "--edge-at-invalid") grid.reconstruction.occlusion_edge_at_invalid = value == "on";
      else if (flag == "--sweep-normals") grid.reconstruction.sweep.world_normals = ParseNormals(value);
      else if (flag == "--feature-families") grid.reconstruction.sweep.feature_families = std::stoi(value);
      else if (flag == "--estimated-families") grid.reconstruction.sweep.estimated_families = std::stoi(value);
      else throw std::invalid_argument("unknown option " + flag);
    }
    for (const std::string& scene : scenes)
      if (!scenic::IsBuiltInScene(scene)) throw std::invalid_argument("--scenes: both or a built-in scene (" + scenic::BuiltInSceneList() + ")");
    if (grid.pairs_per_cell < 1) throw std::invalid_argument("--pairs must be >= 1");
    if (grid.geometry != "side" && grid.geometry != "along") throw std::invalid_argument("--geometry: side or along");
    grid.reconstruction.Check();
  } catch (const std::exception& e) {
    std::cerr << "stereo_grid: " << e.what() << "\nusage: stereo_grid [--out DIR] [--pairs N] [--seed S] "
                 "[--scenes both|NAME] [--geometry side|along] [--matchers dis,sgbm,both,sweep,auto] [--min-zncc X] [--zncc-radius R] [--occlusion-radius R] [--unique-match on|off] [--min-rectified-share X] [--slant-radius CELLS] [--edge-at-invalid on|off] [--sweep-normals none|X,Y,Z[;X,Y,Z...]] [--feature-families N] [--estimated-families N]\n";
    return 2;
  }
  std::vector<scenic::Row> rows;
  for (const std::string& scene : scenes)
    scenic::RunScene(scene, scenic::MakeBuiltInScene(scene), grid, &rows);
  std::filesystem::create_directories(out_dir);
  scenic::WriteCsv(rows, std::filesystem::path(out_dir) / "stereo_grid.csv");
  std::ofstream json(out_dir + "/stereo_grid.json.tmp");
  json << scenic::Summarise(rows).dump(1) << "\n";
  json.close();
  std::filesystem::rename(out_dir + "/stereo_grid.json.tmp", out_dir + "/stereo_grid.json");
  std::cerr << "wrote " << out_dir << "/stereo_grid.csv and stereo_grid.json (" << rows.size() << " rows)\n";
  return 0;
}
