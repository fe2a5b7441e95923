// How much of a pair could give depth at all, from the rendered depth of both views: the
// denominator that tells a pair without overlap from a pair the matcher failed on (issue 13).
#pragma once

#include <cmath>
#include <cstddef>

#include "geometry/types.h"
#include "recon/gray_image.h"
#include "recon/pair_reconstruction.h"
#include "recon/synthetic_sensor.h"

namespace scenic {

// Counts on the pixel grid the image path samples (SamplingStride of the point budget).
struct Covisibility {
  std::size_t sampled = 0;             // grid pixels of the left image
  std::size_t covisible = 0;           // ... whose surface point the right camera sees, unoccluded
  std::size_t covisible_textured = 0;  // ... and whose gradient passes the matcher's texture rule
  double Fraction() const { return sampled ? double(covisible) / double(sampled) : 0.0; }
  // Points given (kept plus dropped by the budget) per co-visible textured pixel; 0 without any.
  double Recall(const ReconstructionReport& report) const;
};

// A left grid pixel with a surface (depth > 0) is co-visible when its surface point lies in front
// of the right camera, projects inside the right image, and one of the four right pixels around
// the projection has a depth within kCovisibleDepthTolerance (relative) + 1 cm of the point's
// (otherwise something occludes it). Textured: the Sobel gradient / 8 reaches
// options.min_gradient, the rule the image path applies before matching. Sizes must agree with
// the camera (std::invalid_argument).
constexpr double kCovisibleDepthTolerance = 0.01;
bool IsCovisible(const DepthImage& left_depth, const DepthImage& right_depth, const Pose& left, const Pose& right,
                 const PinholeCamera& camera, int u, int v);
Covisibility MeasureCovisibility(const DepthImage& left_depth, const DepthImage& right_depth, const GrayImage& left_gray,
                                 const Pose& left, const Pose& right, const PinholeCamera& camera,
                                 const ReconstructionOptions& options = {});

// The best a window matcher could do on a pair: each scored window is compared on its true plane,
// so what keeps it under the photometric check is the views themselves (their scale, lighting,
// sampling), not a matcher's search. Measured on a coarser grid than the image path's (every
// `subsample`-th grid pixel each way). A window is scored when its centre is co-visible and
// textured (as in MeasureCovisibility) and all its (2 zncc_radius + 1)^2 pixels lie on one plane of
// the left depth (within kTruePlaneTolerance of their depth; the plane from the depths at the
// window's ends, which are exact on a mesh's faces): then its ZNCC against the right image under
// that plane's homography (WarpedWindowZncc, as the sweep's slanted windows; windows that leave the
// right image are not scored), and the scale change between the views there, max(s, 1 / s) with
// s = sqrt |det J| the homography's local linear scale (right pixels per left pixel).
constexpr double kTruePlaneTolerance = 0.002;  // relative depth
struct TruePlaneWindows {
  std::size_t windows = 0;  // windows scored
  std::size_t passing = 0;  // ... whose ZNCC reaches the photometric check (options.min_zncc)
  double median_zncc = NAN, median_scale_change = NAN;  // NaN without a window
  double PassingShare() const { return windows ? double(passing) / double(windows) : 0.0; }
};
// Sizes must agree with the camera, subsample >= 1, options.zncc_radius >= 1 (std::invalid_argument).
TruePlaneWindows MeasureTruePlaneWindows(const DepthImage& left_depth, const DepthImage& right_depth,
                                         const GrayImage& left_gray, const GrayImage& right_gray, const Pose& left,
                                         const Pose& right, const PinholeCamera& camera,
                                         const ReconstructionOptions& options = {}, int subsample = 4);

}  // namespace scenic
