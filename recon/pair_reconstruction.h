// Reconstruction of an image pair (section 3.1): dense bidirectional matches, triangulation,
// covariances. The pair may be a collaborative stereo pair or two views of one moving camera;
// relative poses are arbitrary.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "geometry/voxel_map.h"
#include "recon/gray_image.h"
#include "recon/plane_sweep.h"
#include "recon/rectified_stereo.h"

namespace scenic {

struct ReconstructionOptions {
  // Which matcher finds the correspondences:
  //  kDis: DIS optical flow both ways with the pre-warp below (any relative pose);
  //  kSgbm: the rectified path (rectified_stereo.h): semi-global matching on the rectified pair;
  //  kBoth: both; a pixel both match keeps the rectified match when they agree within
  //    max_matcher_disagreement and is dropped when they do not (one of them is wrong); a pixel
  //    only the rectified path matches keeps its match; a pixel only DIS matches keeps DIS's match
  //    where the rectified path did not search (outside its view, or no reliable range), and where
  //    it searched and refused only on a pair it failed on as a whole (min_rectified_share);
  //  kSweep: plane-sweep stereo (plane_sweep.h) over the searched depths; needs no
  //    rectification (any relative pose with a baseline);
  //  kAuto: chosen per pair from its geometry by ChooseMatcher; where that is kBoth and it keeps
  //    under auto_retry_share of the point budget, the plane sweep runs as well and the pair keeps
  //    whichever kept more points. Measured on the stereo grid (seed 2, one pair per cell; cells
  //    where auto keeps > 10 % fewer points than the best of DIS, rectified and sweep; pairs swept
  //    twice): no retry room 13 / gallery 10 of 90; share 0.05: 11 / 7; 0.25: 9 / 7; 0.5: 6 / 7, on
  //    27 % of the pairs; always: 3 / 6 on every rectifiable pair. Tried first: the sweep instead of
  //    both where the rectified path gave disparities to under half its textured pixels, 18 of 90
  //    on the room (many partial-overlap pairs have a low share and plenty of points). With the
  //    sweep's slanted windows and occlusion rule across gaps (the sweep alone then kept more than
  //    both in most cells): 0.5: 7 / 8; 0.75: 4 / 1 (from the grid's runs of both and the sweep on
  //    the same pairs); 1, the sweep wherever both left part of the budget: 1 / 3, on 44 of 78 and
  //    37 of 72 rectifiable pairs. 1 is the default: the retry's cost is time, its gain points.
  enum class Matcher { kAuto, kDis, kSgbm, kBoth, kSweep };
  Matcher matcher = Matcher::kAuto;
  SgbmOptions sgbm;
  PlaneSweepOptions sweep;
  // The depths (along the left optical axis) of the surfaces the map already holds in the left
  // view, set per pair by a caller that has a map (KnownDepthRange in raycast/map_depth.h); 0, 0:
  // unknown. When known, the rectified path and the plane sweep search the disparities of [min / known_depth_margin,
  // max x known_depth_margin] (inside [near, far]) instead of the camera's whole [near, far], so
  // most pairs need no coarse pass to find their window.
  double known_min_depth = 0, known_max_depth = 0;
  double known_depth_margin = 1.25;
  double max_matcher_disagreement = 1.0;  // pixels, in the right image
  // kBoth: where the rectified path searched a pixel and gave it no disparity, DIS's match is kept
  // only when the rectified path gave disparities to under this share of the textured pixels the
  // image path samples (SampledShareWithDisparity: it failed on the pair as a whole, and DIS is the
  // fallback); above, the pixel is refused.
  double min_rectified_share = 0.5;
  double auto_retry_share = 1.0;  // kAuto: the share of point_budget under which the sweep is tried too
  // Matching: OpenCV DIS optical flow in both directions, from preset 0 = ultrafast, 1 = fast or
  // 2 = medium, then these overrides. Measured on a rendered 640 x 480 plane pair at 2 m with a
  // 0.3 m baseline (83 px disparity; docs/architecture.md): medium with 8-px patches kept 37 % of the textured
  // pixels through the forward-backward check, 12-px patches 74 % in 20 ms for both flows
  // (16-px patches lose the large displacement); finest scale 1 keeps 87 % but takes 72 ms;
  // variational refinement made the flow worse on this texture. The fast preset fails outright.
  int dis_preset = 2;
  int dis_patch_size = 12;
  int dis_finest_scale = 2;
  int dis_variational_iterations = 0;
  // Pre-warp of the right image before matching, so that DIS only has to follow a small residual
  // (it does not follow large displacements; docs/architecture.md). Matches are mapped back through the warp.
  //  kNone: match the images as they are.
  //  kRotation: the infinite homography K R K^-1 (the right view turned into the left camera's
  //    orientation): removes rotation, leaves the baseline's full parallax.
  //  kFixationPlane (default): kRotation, and also the homography of the fronto-parallel plane (in
  //    the left camera) through the point where the two principal rays meet, K (R + t n^T / d) K^-1,
  //    under which a verged pair has no displacement at its fixation depth; each pixel keeps the
  //    match with the smaller forward-backward error (a fixation far from the surfaces seen adds
  //    displacement instead). Pairs whose rays do not meet in front of both cameras within
  //    [near, far] use kRotation alone. Costs a second pair of flows (~12 ms at 640 x 480).
  enum class Prewarp { kNone, kRotation, kFixationPlane };
  Prewarp prewarp = Prewarp::kFixationPlane;
  double max_forward_backward_error = 1.0;  // pixels: the "bidirectional" consistency check
  // Photometric check of every match (photometric.h): the ZNCC of the (2 r + 1)^2 patches around
  // it, in the images as matched (DIS: the pre-warped right image; rectified path: the rectified
  // pair), must reach min_zncc; flat patches fail. -1 turns it off. Chosen on the room's stereo
  // grid (seed 1, one pair per cell; docs/stereo.md), the rectified path's points beyond 4 sigma of their
  // covariance / its median points per pair. With the first coarse range (percentiles): 7 x 7 at
  // 0.5: 4.6 % / 18.7 k, at 0.7: 3.3 % / 18.4 k, at 0.85: 1.7 % / 18.0 k; 11 x 11 at 0.85: 0.83 % /
  // 17.1 k. With the coarse window of rectified_stereo.cpp: 11 x 11 at 0.85: 0.49 % / 17.7 k, at
  // 0.9: 0.24 % / 15.9 k; 15 x 15 at 0.85: 0.22 % / 16.1 k, at 0.9: 0.09 % / 12.8 k. Smooth texture
  // correlates well at wrong places on small patches. The bound (0.2 %) decided; the grid's
  // other seed and the gallery check it.
  double min_zncc = 0.9;
  int zncc_radius = 7;
  // Where the pair can be rectified, a match must also be the only place on its epipolar line
  // where the photometric check passes (UniqueAlongRow in photometric.h): a repetitive texture
  // passes the check one or two periods off as well (the chessboard of the real-pairs test).
  bool require_unique_match = true;
  // Occlusion boundaries (NearDisparityEdges in rectified_stereo.h): a match (of either matcher)
  // within occlusion_edge_radius pixels of a disparity step of the rectified path over
  // occlusion_edge_step pixels (and, with occlusion_edge_at_invalid, of the edge of a region
  // without disparities) is refused. 0 = off. Measured on Aloe (the rectified path's points beyond
  // 4 sigma / its points): off 1.66 % / 11.2 k; radius 7 with steps only 0.70 % / 8.4 k, with
  // invalid edges too 0.03 % / 6.8 k; radius 4 with both 0.05 % / 9.4 k. The room's stereo grid
  // (seed 1, median points of the rectified path): off 12.8 k, radius 4 10.8 k, radius 7 8.5 k.
  int occlusion_edge_radius = 4;
  double occlusion_edge_step = 2.0;
  bool occlusion_edge_at_invalid = true;
  double min_gradient = 2.0;                 // gray levels per pixel (Sobel / 8) at a kept pixel
  // Triangulation filters.
  double max_reprojection_error = 1.0;       // pixels, in either image
  double min_triangulation_angle = 1.0 * 3.14159265358979323846 / 180.0;  // radians
  double max_range = 0.0;                    // metres from the left camera; 0 = the camera's far
  double pixel_sigma = 0.5;                  // pixels: noise propagated into each covariance
  int point_budget = 20000;                  // about this many points per pair at most
  double min_baseline = 1e-6;                // metres: below, the pair is degenerate
  void Check() const;                        // throws std::invalid_argument naming the field
};

struct ReconstructionReport {
  std::string degenerate_reason;  // non-empty when the pair gave no points by construction
  std::size_t pixels_sampled = 0;
  std::size_t rejected_low_texture = 0;
  std::size_t rejected_forward_backward = 0;  // DIS's forward-backward check, the sweep's left-right check
  std::size_t rejected_out_of_image = 0;
  std::size_t rejected_no_disparity = 0;    // the rectified path had no consistent disparity
  std::size_t rejected_disagreement = 0;    // kBoth: the two matchers disagreed; the sweep: two of its families
  std::size_t rejected_photometric = 0;     // the patches around the match do not correlate
  std::size_t rejected_occlusion_edge = 0;  // the pixel lies at an edge of the rectified disparities
  std::size_t rejected_ambiguous = 0;       // the patches correlate elsewhere on the epipolar line too (checked
                                            // on the points the budget picks only: TriangulateMatches)
  std::size_t matched = 0;  // passed the matching rules (all but the uniqueness, which the budget runs)
  std::size_t rejected_parallel = 0;
  std::size_t rejected_behind_camera = 0;
  std::size_t rejected_reprojection = 0;
  std::size_t rejected_small_angle = 0;
  std::size_t rejected_beyond_range = 0;
  std::size_t dropped_by_budget = 0;
  std::size_t kept = 0;
  double prewarp_depth = 0;  // depth of the fixation-plane hypothesis (0: none)
  std::string matcher;         // the matcher that ran: "dis", "sgbm", "both" or "sweep" (ToString)
  std::string matcher_reason;  // why (the geometry that chose it, or "requested")
  double min_disparity = 0, max_disparity = 0;  // the rectified path's searched range
  int sweep_planes = 0;             // the plane sweep: planes swept (0: it did not run)
  double sweep_plane_step = 0;      // and their spacing in right-image pixels (max_plane_step unless capped)
  int sweep_families = 0;           // families of planes swept (the fronto-parallel one and every other SweepPair swept)
  double rectified_share = 0;  // the rectified path: share of the sampled textured pixels given a disparity
  bool searched_known_depths = false;  // the rectified path or the sweep searched the map's known depths
  double seconds_matching = 0;
  double seconds_triangulation = 0;  // with the budget and its uniqueness checks (TriangulateMatches)
  std::string ToString() const;
};

struct ReconstructionResult {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;  // m^2
  ReconstructionReport report;
};

// Stride of the pixel grid that is sampled for a pair: about twice the point budget of pixels
// (matching and the triangulation rules reject some).
int SamplingStride(const PinholeCamera& camera, int point_budget);

// Why a pair cannot give depth before looking at its pixels ("" if it can): a baseline under
// options.min_baseline (the same centre: no motion or pure rotation).
std::string DegenerateGeometryReason(const Pose& left, const Pose& right, const ReconstructionOptions& options);

// Names of the matchers as the CLI spells them: "auto", "dis", "sgbm", "both", "sweep".
std::string ToString(ReconstructionOptions::Matcher matcher);
ReconstructionOptions::Matcher ParseMatcher(const std::string& name);  // throws std::invalid_argument

// The matcher for a pair by its geometry, and why: both when the pair can be rectified, the plane
// sweep when it cannot (an epipole in or near an image: motion along the view). Decided on the
// stereo grid (docs/stereo.md, 360 pairs of room and gallery): "both" kept at least as many points as the
// better of DIS and the rectified path alone in 161 of 180 cells and never under 90 % of it, with
// as few beyond 4 sigma as the rectified path alone (0.06 %, seed 2); a vergence threshold
// (rectified alone above 25 degrees, the first rule tried) kept fewer (median 13.6 k against 16.6 k
// on the room, seed 1). On the grid's pairs with the baseline along the view (--geometry along,
// room, seed 2, all 90 unrectifiable) the sweep kept a median 13.4 k points against DIS's 880, and
// 14 of the 78 pairs with a co-visible fraction of at least 30 % under 1,000 points against 33.
// (ReconstructPair's kAuto also retries a poor "both" with the sweep: auto_retry_share.)
struct MatcherChoice {
  ReconstructionOptions::Matcher matcher;
  std::string reason;
};
MatcherChoice ChooseMatcher(const Pose& left, const Pose& right, const PinholeCamera& camera);

// Whether kAuto, having run "both" and kept `points_kept`, tries the plane sweep as well (under
// auto_retry_share of the point budget).
bool AutoTriesTheSweep(const ReconstructionOptions& options, std::size_t points_kept);

// The point budget's choice among `candidates` ordered ones: min(budget, candidates) slots at the
// evenly spaced positions slot * candidates / slots, each pick checked by `accept`; the slots of
// refused picks are drawn again, evenly spaced over the candidates not yet checked, until the
// slots are full or every candidate was checked. So the picks (in order) number min(budget,
// accepted candidates), spread over all of them as the evenly spaced subset of the accepted ones
// would be, and where nothing is refused they are that subset. `accept` runs in parallel, each
// candidate at most once; `refused` counts the refusals. Deterministic (independent of threads).
std::vector<std::size_t> BudgetPicks(std::size_t candidates, std::size_t budget,
                                     const std::function<bool(std::size_t)>& accept, std::size_t* refused);

// Pixel correspondences (left pixel, right pixel) to points: triangulation, the rejection rules
// and covariances, then the point budget (BudgetPicks). Shared by the image path and the synthetic
// sensor. `late_check` (thread safe; empty: none) is a rule run only on the points the budget
// would keep (the image path's uniqueness along the epipolar line: the dearest rule, run on ~20 k
// instead of ~50 k matches); its refusals count as rejected_ambiguous, and the slots of refused
// picks are drawn again (BudgetPicks).
using LateCheck = std::function<bool(const Eigen::Vector2d& left_px, const Eigen::Vector2d& right_px)>;
void TriangulateMatches(const PinholeCamera& camera, const Pose& left, const Pose& right,
                        const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& matches,
                        const ReconstructionOptions& options, ReconstructionResult* result,
                        const LateCheck& late_check = {});

// The whole image path. Bad input (different sizes, empty images, camera failing Check(),
// non-finite poses) throws std::invalid_argument; a degenerate pair (zero baseline, pure
// rotation, an image without texture) returns no points and says why in the report.
// The depth, in the left camera, of the point where the two principal rays meet (the midpoint of
// their closest points), or 0 when they are parallel, meet behind a camera, or outside either
// camera's [near, far].
double FixationDepth(const Pose& left, const Pose& right, const PinholeCamera& camera);

// The homography taking a left pixel to the right pixel of the same point of the fronto-parallel
// plane (in the left camera) at `plane_depth`: K (R + t n^T / d) K^-1 with X_R = R X_L + t; for
// plane_depth <= 0 the plane at infinity, K R K^-1 (rotation only).
Eigen::Matrix3d PrewarpHomography(const Pose& left, const Pose& right, const PinholeCamera& camera, double plane_depth);

// The same for any plane n^T X = distance of the left camera's frame (n a unit normal, distance >
// 0: the plane's distance from the left camera centre): K (R + t n^T / distance) K^-1. The plane
// sweep's slanted windows (PlaneSweepOptions::slant_radius). Throws std::invalid_argument for
// distance <= 0 or a non-finite normal.
Eigen::Matrix3d PlaneHomography(const Pose& left, const Pose& right, const PinholeCamera& camera, const Eigen::Vector3d& normal,
                                double distance);

// Both of the above for one pair, its relative pose and camera matrix computed once (the plane
// sweep asks for a homography per plane and per candidate pixel).
class PlaneHomographies {
 public:
  PlaneHomographies(const Pose& left, const Pose& right, const PinholeCamera& camera);
  Eigen::Matrix3d Of(const Eigen::Vector3d& normal, double distance) const;  // PlaneHomography
  Eigen::Matrix3d AtDepth(double plane_depth) const;                         // PrewarpHomography

 private:
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
  Eigen::Matrix3d k_, k_inverse_;
};

ReconstructionResult ReconstructPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                     const Pose& right_pose, const PinholeCamera& camera,
                                     const ReconstructionOptions& options = {});

// Integrates a pair's points into the map, carving free space from both camera centres.
IntegrationReport IntegrateReconstruction(VoxelMap* map, const ReconstructionResult& result,
                                          const Pose& left_pose, const Pose& right_pose);

}  // namespace scenic
