// How much of a pair could give depth at all, from the rendered depth of both views: the
// denominator that tells a pair without overlap from a pair the matcher failed on (issue 13).
#pragma once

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

}  // namespace scenic
