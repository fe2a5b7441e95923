// Plane-sweep stereo (Collins 1996; Gallup et al. 2007, "Real-time plane-sweeping stereo with
// multiple sweeping directions") for the pairs the rectified path cannot serve: an epipole in or
// near an image (the second camera ahead of or behind the first along its view), which is where
// most of scenic's pairs landed in the experiment (issue 13: 91 of 150 pairs on the room, seed 1;
// DIS failed on 46 of the 47 co-visible ones among them). It needs no rectification: for each of a
// family of parallel planes (fronto-parallel to the left camera first, then, where those leave the
// point budget unmatched, families with other normals, among them the planes of the pair's sparse
// features (sweep_directions.h): SweepPair), the right image is warped into
// the left view by the plane's homography, and every sampled left pixel scores the plane by the
// ZNCC of its (2 r + 1)^2 window against the warped window. The score's parabola through the best
// plane and its two neighbours gives a sub-plane depth. A pixel keeps it when
//  - the ZNCC of its window under the homography of its family's plane through that point passes
//    the photometric check (or, where that fails, a window slanted to the plane its neighbours'
//    depths span),
//  - the planes reaching the threshold form one run (the sweep's uniqueness rule, as
//    UniqueAlongRow's on a rectified row),
//  - the best plane is not at an end of the planes swept (the true depth may lie beyond),
//  - it is not near an occlusion boundary (NearDisparityEdges on the grid of sampled pixels; near a
//    region without depths only where that region is an occlusion, GapIsOcclusion),
//  - the sweep from the right camera leads back to it (the left-right check; its best plane where
//    its own photometric check refused the pixel, PlaneSweep::best_depth),
//  - the families agree on it (MergeFamily).
// Wide depth ranges go coarse to fine
// (PlaneSweepOptions). Measured: the stereo grid, real photographs (docs/stereo.md).
//
// Deterministic: every plane's scores are computed alone and each pixel's curve is read in plane
// order, whatever the number of threads.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "recon/gray_image.h"

namespace scenic {

constexpr int kMaxPlanes = 4096;

struct PlaneSweepOptions {
  // The planes are spaced so that no sampled point of the left image moves more than this many
  // pixels in the right image from one plane to the next (the sweep's counterpart of whole-pixel
  // disparity steps).
  double max_plane_step = 1.0;
  // When the searched depths need more than min_planes_for_coarse_pass planes, a coarse pass
  // (images reduced 4 times, every 4th plane, 7 x 7 windows, the same checks) finds the depths of
  // the scene, and each tile of 96 x 96 pixels sweeps only the planes its coarse matches span
  // (widened by two coarse planes each side; at most max_planes; where the tile has no coarse match,
  // the max_planes planes holding most of the image's). A pixel whose true depth lies outside its
  // tile's planes peaks at an end of them and is refused (kAtRangeEnd). When the coarse pass finds
  // nothing reliable and the depths need more than max_planes, the whole range is swept with
  // max_planes planes spaced wider (the result says so).
  int min_planes_for_coarse_pass = 48;
  int max_planes = 192;
  // The left-right check: the sweep is run again from the right camera (over the depths, there,
  // of the left sweep's matches), and a left match stands only when the right sweep's depth at its
  // right pixel leads back to within this many pixels of it, as SGBM's disp12MaxDiff. The right
  // sweep's depth is its match's, or its best plane's where it refused the pixel at the
  // photometric check alone (PlaneSweep::best_depth; none where it refused it as ambiguous, at its
  // range's end or at an occlusion edge). 0 = off.
  double left_right_max_diff = 1.0;
  // The occlusion-boundary rule's radius around depth steps for the sweep (when the image path's
  // rule is on; around the edges of regions without depths it keeps the image path's radius): its
  // 15 x 15 windows carry the nearer surface's depth up to their radius across an edge, further
  // than SGBM's 5 x 5 blocks. Measured on Middlebury's Aloe (the sweep's points beyond 4 sigma /
  // points scored), with both radii equal: 4 (the rectified path's) 0.31 % / 3.2 k, 6: 0.04 % /
  // 2.4 k, 8: 0 / 1.7 k; on the chessboard rig 6 for both kept 798 of 10.2 k points on the board
  // (its flat squares are regions without depths). 6 around steps and 4 around regions without
  // depths: Aloe 0.09 % / 3.2 k, the board 0.00 % / 9.3 k.
  int occlusion_edge_radius = 6;
  // Around regions without depths, the occlusion rule refuses only where the region is an occlusion
  // (GapIsOcclusion: the depth across it differs from the pixel's, extrapolated, by more than one
  // plane; or the far side lies more than occlusion_gap_walk pixels away): on surfaces seen obliquely
  // from a wide baseline, matches are patchy and the holes between them are not occlusions. false:
  // every matched pixel within the image path's radius of a region without depths is refused.
  bool occlusion_across_gaps = true;
  int occlusion_gap_walk = 64;  // pixels
  // Slanted windows: a candidate whose window fails the photometric check fronto-parallel at its
  // sub-plane depth is checked once more on the plane through its point with the normal fitted to
  // the candidates' points around it (the grid pixels within slant_radius grid cells whose depth lies
  // within 10 % of its own, at least 6, not seen at a grazing angle: FittedNormal). A surface seen
  // obliquely from a wide baseline is foreshortened differently in the two views, and a
  // fronto-parallel window there does not correlate even at the true depth: on the stereo grid's
  // wide pairs (1-1.5 m at 2 m) 6-38 % of the co-visible textured pixels reach 0.9 fronto-parallel
  // at the true depth, 73-96 % on the true tangent plane. The depth stays the sweep's; the normal
  // only shapes the window. Measured on the stereo grid (seed 2, one pair per cell, the sweep alone,
  // 0 -> 2): median points side room 11.2 k -> 14.8 k, side gallery 12.9 k -> 13.3 k, along room
  // 13.4 k -> 14.3 k, along gallery 11.8 k -> 12.6 k; gross errors and points beyond 4 sigma unchanged
  // (0.00 % beyond 4 sigma on all four). 0 = off.
  int slant_radius = 2;
  // Sweeping directions besides the fronto-parallel one (Gallup et al. 2007): each a unit normal in
  // the world frame, whose family of planes {X : normal^T (X - camera centre) = d, d > 0} is swept
  // from each camera as well. A surface seen obliquely by the left camera is a plane of some family,
  // and its windows correlate under that family's homographies where fronto-parallel ones do not.
  // The families' matches are merged per grid pixel (SweepPair). Default: the horizontal planes
  // below and above the cameras (floors, table tops; ceilings), the world's z being up (design.md).
  std::vector<Eigen::Vector3d> world_normals = {{0, 0, -1}, {0, 0, 1}};
  // Planes of the pair's sparse features (sweep_directions.h: SIFT keypoints matched under the
  // pair's epipolar geometry, triangulated, and the normals of the planes they lie on, sequential
  // RANSAC): after world_normals, up to feature_families of them that IsNewFamily, each the plane of
  // at least min_feature_plane_points points within feature_plane_tolerance times their distance
  // from the left camera. Needs no match of the sweep's, so it serves the wide pairs where the
  // families before it match too little for DominantNormals. 0: none.
  int feature_families = 2;
  int min_feature_plane_points = 30;
  double feature_plane_tolerance = 0.01;
  // Sweeping directions found in the pair's matches (Gallup et al. also use sparse points): after
  // the fronto-parallel family, world_normals and the feature families, the normals fitted to the matched pixels
  // are clustered (DominantNormals) and up to estimated_families of them, each the normal of at least
  // min_family_support matched grid pixels, swept as families too. 0: none.
  int estimated_families = 2;
  int min_family_support = 50;
  // No further family is swept once this many grid pixels have a match: the families serve pairs
  // that would leave part of the point budget unused. 0: every family, except in the image path
  // (ReconstructPair), which then stops at its point budget.
  std::size_t enough_matches = 0;
  // Two families' matches of one pixel agree when their points project within this many pixels of
  // each other in the right image; where matches disagree the pixel keeps none (kFamiliesDisagree).
  double family_agreement = 1.0;
  void Check() const;  // throws std::invalid_argument naming the field
};

// The rules a sweep applies, shared with the rest of the image path (ReconstructionOptions).
struct SweepRules {
  int radius = 7;           // the ZNCC window is (2 radius + 1)^2 (zncc_radius)
  double min_zncc = 0.9;    // the photometric check (min_zncc), of the window at the sub-plane depth
  // A pixel's best plane must reach min_zncc - candidate_margin to be checked at its sub-plane
  // depth: planes a pixel apart sample the score up to half a pixel off its peak, which on fine
  // texture is below the threshold (Middlebury's Aloe: 27 k of 88 k sampled pixels refused with the
  // planes' own score, 4 k by the same check at SGBM's sub-pixel disparity).
  double candidate_margin = 0.15;
  int occlusion_edge_radius = 4;      // pixels around a step of the depths; 0 = off
  double occlusion_edge_step = 2.0;   // pixels of displacement per pixel between grid neighbours
  bool occlusion_edge_at_invalid = true;
  int invalid_edge_radius = 4;        // pixels around the edge of a region without depths
};

enum class SweepStatus : std::uint8_t {
  kMatched,
  kOutOfImage,     // the window is inside the right image (and in front of it) for no plane
  kNoMatch,        // no plane reaches min_zncc (or every window is flat)
  kAmbiguous,      // the planes reaching min_zncc form more than one run
  kAtRangeEnd,     // the best plane is the nearest or the farthest swept
  kOcclusionEdge,  // near a step of the grid's depths or the edge of a region without them
  kInconsistent,   // the sweep from the right camera does not lead back to the pixel
  kFamiliesDisagree,  // two sweeping directions matched the pixel at different depths
};

// One pixel's score curve over the planes, read in plane order (the sweep keeps one per sampled
// pixel and never the whole cost volume). Scores are ZNCC values; NaN for a plane where the window
// leaves the right image or is flat.
class SweepCurve {
 public:
  void Add(float score, bool inside, double min_zncc);
  // The status of the curve after `planes` planes (kMatched, kOutOfImage, kNoMatch, kAmbiguous or
  // kAtRangeEnd) and, when matched, the sub-plane index of the best score: the vertex of the
  // parabola through the best plane and its neighbours, within half a plane of the best. A curve
  // whose best reaches `min_candidate` (not min_zncc) is a candidate: between planes the score at
  // the true depth can lie above the planes' (the caller checks the score at the sub-plane depth).
  SweepStatus Classify(int planes, double min_candidate, double* plane_index) const;
  float best() const { return best_; }
  // The sub-plane index of the best score, whatever the status: the vertex of the parabola through
  // the best plane and its neighbours, within half a plane of the best; NaN when no plane scored.
  double BestIndex() const;

 private:
  float best_ = -2, before_best_ = NAN, after_best_ = NAN, last_ = NAN;
  int best_plane_ = -1, planes_seen_ = 0, runs_ = 0;
  bool last_above_ = false, any_inside_ = false;
};

// The result on the grid of sampled pixels (u, v) = (stride / 2 + i stride, stride / 2 + j stride).
struct PlaneSweep {
  int stride = 1, columns = 0, rows = 0;
  // The planes {X : plane_normal^T X = 1 / inverse_distances[i]} (left camera frame), increasing:
  // fronto-parallel (plane_normal +z), 1 / depth along the left optical axis. A sweep of several
  // families (PlaneSweepOptions::world_normals) reports its fronto-parallel family's planes here.
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();
  std::vector<double> inverse_distances;
  double largest_step = 0;             // pixels: the spacing the planes got (max_plane_step unless capped)
  std::string coarse_reason;           // non-empty: the coarse pass found nothing, and the spacing is wider
  std::size_t planes_swept = 0;        // grid pixels x planes scored (the work done)
  int families = 1;                    // families of planes swept (SweepPair: 1 + the other families it swept)
  std::vector<SweepStatus> status;     // per grid pixel, row-major
  std::vector<float> depth;            // per grid pixel: the depth along the left optical axis (NaN unless matched)
  std::vector<float> plane_score;      // per grid pixel: the best plane's ZNCC (NaN if none)
  std::vector<float> score;            // per grid pixel: the ZNCC at the sub-plane depth of a candidate (NaN if none)
  // Per grid pixel: the depth of the best plane (BestIndex), whatever the pixel's status; NaN where
  // no plane scored. The left-right check reads the sweep from the right camera here where that
  // sweep refused the pixel at the photometric check (kNoMatch), as SGBM's check reads the winners
  // of its right disparities.
  std::vector<float> best_depth;
  // Per grid pixel: the unit normal (left camera, oriented away from it) of the window that passed
  // the photometric check when it was not fronto-parallel (a slanted window, or the window of a
  // family of world_normals); zero where the fronto-parallel window passed or the pixel is not matched.
  std::vector<Eigen::Vector3f> normal;
  // The grid pixel of left pixel p, or -1 when p is not a grid pixel; and the pixel of grid (i, j).
  long Index(const Eigen::Vector2d& p) const;
  Eigen::Vector2i Pixel(int i, int j) const { return {stride / 2 + i * stride, stride / 2 + j * stride}; }
};

// A left pixel's ray meets a family's planes only where normal^T ray >= kMinFacing (80 degrees off
// the normal at most): elsewhere it is not swept (kOutOfImage).
constexpr double kMinFacing = 0.17364817766693033;  // cos 80 degrees

// Two sweeping directions less than 20 degrees apart are one family (IsNewFamily against the
// fronto-parallel one, DominantNormals, DominantPlaneNormals).
constexpr double kFamilySeparationCos = 0.9396926207859084;  // cos 20 degrees

// The planes of the family with unit normal `normal` (left camera frame; default fronto-parallel)
// whose points of the left image lie between depths min_depth and max_depth (0 < min_depth <
// max_depth) along the optical axis, at the pixels facing the planes (kMinFacing): spaced
// uniformly in the largest displacement over the image, per inverse distance, that a point of the
// left image (on a 16 x 12 sample of pixels) has in the right image while it lies inside it (and
// in front of its camera: elsewhere it cannot be matched). {inverse distances, increasing; the
// spacing in pixels}. Fronto-parallel, the inverse distances are inverse depths.
std::pair<std::vector<double>, double> SweepPlanes(const Pose& left, const Pose& right, const PinholeCamera& camera,
                                                   double min_depth, double max_depth, const PlaneSweepOptions& options,
                                                   const Eigen::Vector3d& normal = Eigen::Vector3d::UnitZ());

// The sweep of the left grid of `stride` over [min_depth, max_depth]: the fronto-parallel family,
// then each of options.world_normals that IsNewFamily, then the normals of the planes of the pair's
// sparse features (feature_families) that IsNewFamily, then the sweep's own dominant normals (estimated_families),
// until options.enough_matches grid pixels have a match; merged per grid pixel by MergeFamily: a
// pixel one family matched keeps that match; one several matched keeps the match of the best score
// (ZNCC at its sub-plane depth; the first family on a tie) when their points agree
// (family_agreement), none otherwise (kFamiliesDisagree); one any family found ambiguous keeps none
// (kAmbiguous); one no family matched keeps the fronto-parallel family's status. Throws
// std::invalid_argument for different image sizes, a camera of another size, or a depth range
// that is not 0 < min < max.
PlaneSweep SweepPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                     const PinholeCamera& camera, double min_depth, double max_depth, int stride,
                     const SweepRules& rules, const PlaneSweepOptions& options);

// Folds the sweep of one more family, `other`, into `merged` (SweepPair's rule; both of one left
// grid). A pixel either found ambiguous (its windows correlate at more than one place along the ray:
// a repetitive texture, whatever the window's shape) or two families matched at points more than
// `agreement` pixels apart in the right image is refused (kAmbiguous, kFamiliesDisagree) and stays
// so, whatever a later family says. Otherwise a pixel keeps the match of the better score (merged's
// on a tie), or takes other's where merged has none; a match taken from `other` brings its window's
// normal (its slanted window's, or its family's plane normal). Throws std::invalid_argument unless
// the grids are one.
void MergeFamily(const PlaneSweep& other, const Pose& left_pose, const Pose& right_pose, const PinholeCamera& camera,
                 double agreement, PlaneSweep* merged);

// Whether the family of planes with this world normal is worth sweeping from the left camera: its
// normal is more than 20 degrees off the left optical axis (else it is nearly the fronto-parallel
// family) and some pixel of the image faces its planes (kMinFacing).
bool IsNewFamily(const Eigen::Vector3d& world_normal, const Pose& left_pose, const PinholeCamera& camera);

// The dominant normals of the surfaces a sweep matched (world frame, away from the left camera):
// each matched grid pixel's FittedNormal (radius 2 cells), clustered by support (the fitted
// normals within 10 degrees of a direction, the direction chosen among ~2000 spread over the sphere,
// then refined to the mean of its support). At most `count` normals, each supported by at least
// min_support pixels, in decreasing support, none within 20 degrees of another, of an `excluded`
// world normal or of the left camera's optical axis (the fronto-parallel family's normal).
// Deterministic: at most 4000 fitted normals, evenly spaced over the matched pixels, are clustered.
std::vector<Eigen::Vector3d> DominantNormals(const PlaneSweep& sweep, const Pose& left_pose, const PinholeCamera& camera,
                                             const std::vector<Eigen::Vector3d>& excluded, int count, int min_support);

// One family of the sweep: planes with the world normal `world_normal` (as in
// PlaneSweepOptions::world_normals), or fronto-parallel to each camera when nullopt (the left sweep
// to the left camera, the left-right check's to the right one). options.world_normals is ignored.
PlaneSweep SweepFamily(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                       const PinholeCamera& camera, double min_depth, double max_depth, int stride, const SweepRules& rules,
                       const PlaneSweepOptions& options, const std::optional<Eigen::Vector3d>& world_normal);

// The sweep's occlusion rule around regions without depths (PlaneSweepOptions::occlusion_across_gaps),
// on the grid's plane indices: whether a region without depths near grid pixel (i, j) is an
// occlusion, not a hole in the matches: walking from the pixel in any of the 8 grid directions, a pixel without a depth within
// `radius` cells, then across those to the first pixel with one, within max_cells more; that
// pixel's plane index differs by more than one plane from the pixel's, extrapolated along the
// walk (by the step to its neighbour on the other side; none when that one has no depth); or no
// pixel with a depth is reached (the far side is unknown). A half-occluded strip beside a nearer
// surface is as wide as the displacement jump across it, and the pixels on its near side whose
// windows reached into the nearer surface carry its depth: across the strip lies the farther one.
// The far side must agree within one plane (the sweep's resolution, max_plane_step pixels): the
// step rule's allowance (occlusion_edge_step per pixel, 4 planes per grid cell) let through, on
// Middlebury's Aloe, the points of the pot beside the leaves that carry a leaf's depth (0.43 % of the
// sweep's points beyond 4 sigma; one plane: 0.19 %; the rule around every region without depths:
// 0.09 %, with 3.2 k points scored there against 4.7 k, and 9.3 k on the chessboard rig's board
// against 26.2 k). Throws std::invalid_argument unless plane_index is columns x rows (row-major,
// NaN: no depth) and (i, j) one of its pixels with a depth.
bool GapIsOcclusion(const std::vector<double>& plane_index, int columns, int rows, int i, int j, int radius,
                    int max_cells);

// The oracle of the sweep's score: the ZNCC of the left window around integer pixel p and the
// right image sampled (bilinearly, in double) at h applied to each of the window's pixels; NaN when
// a sample falls outside the right image or behind its camera (h's third coordinate <= 0), or a
// window is flat (variance under 1e-6 gray levels^2).
double WarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right,
                        const Eigen::Matrix3d& h, int radius);

// WarpedWindowZncc, faster (the sweep's sub-plane check): the window's four corners decide whether
// every sample lies inside the right image and in front of its camera (the third coordinate is
// affine in the pixel, so positive at the corners means positive over the square; the image of the
// square is then a convex quadrilateral, inside the convex image when its corners are), and the
// homography advances by its first column along a row instead of a product per sample. The same
// value up to rounding (the oracle tests compare the sweep's scores with WarpedWindowZncc).
double FastWarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right,
                            const Eigen::Matrix3d& h, int radius);

}  // namespace scenic
