// Real image pairs that nobody here rendered (issue 13's "hard images"): the photographs Debian's
// opencv-doc package ships in examples/data.
//  - The stereo rig of OpenCV's stereo_calib sample: 13 pairs of a 9 x 6 chessboard (640 x 480,
//    grayscale). The rig is calibrated here with OpenCV (calibrateCamera per camera, then
//    stereoCalibrate), the images undistorted onto the left camera's intrinsics, and every point
//    that lands on the board is scored against the board's plane (solvePnP of its corners). A
//    repetitive pattern: the case where a matcher finds a wrong match that correlates well.
//  - Middlebury's Aloe (2006, full size 1282 x 1110, rectified, ground-truth disparities), halved.
//    The pair is an ideal rig (same intrinsics, baseline along x), so each pixel's true depth is
//    f B / d_true; f and B only set the scale, the errors are relative.
// Scored as in the stereo grid: relative depth error along the left camera's ray; gross errors are
// those over 2.5 % of the true depth (the grid's 5 cm at 2 m); "confident" gross errors are the
// gross errors beyond 4 sigma of the point's own covariance along that ray.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "recon/pair_reconstruction.h"

namespace scenic {
namespace {

const std::string kData = SCENIC_OPENCV_SAMPLE_DATA;
constexpr double kGrossRelative = 0.025;

cv::Mat Load(const std::string& name, int flags = cv::IMREAD_GRAYSCALE) {
  cv::Mat image = cv::imread(kData + "/" + name, flags);
  if (image.empty()) throw std::runtime_error("cannot read " + kData + "/" + name + " (Debian package opencv-doc)");
  return image;
}

GrayImage ToGray(const cv::Mat& m) {
  GrayImage g{m.cols, m.rows, {}};
  g.pixels.assign(m.datastart, m.dataend);
  return g;
}

struct Score {
  std::size_t points = 0, scored = 0, gross = 0, confident_gross = 0;
  std::vector<double> relative;
  void Add(const Score& o) {
    points += o.points, scored += o.scored, gross += o.gross, confident_gross += o.confident_gross;
    relative.insert(relative.end(), o.relative.begin(), o.relative.end());
  }
  double Median() const {
    if (relative.empty()) return NAN;
    std::vector<double> r = relative;
    std::nth_element(r.begin(), r.begin() + long(r.size() / 2), r.end());
    return r[r.size() / 2];
  }
  double GrossRate() const { return scored ? double(gross) / double(scored) : 0; }
  double ConfidentRate() const { return scored ? double(confident_gross) / double(scored) : 0; }
};

// Scores a point whose true range along the left camera's ray (left camera at the origin) is
// `true_range`: the relative error, gross beyond kGrossRelative, confident beyond 4 sigma.
void ScorePoint(const Eigen::Vector3d& p, const Eigen::Matrix3d& covariance, double true_range, Score* s) {
  const Eigen::Vector3d ray = p.normalized();
  const double error = std::abs(p.norm() - true_range);
  ++s->scored;
  s->relative.push_back(error / true_range);
  if (error <= kGrossRelative * true_range) return;
  ++s->gross;
  if (error > 4 * std::sqrt(ray.dot(covariance * ray))) ++s->confident_gross;
}

// ---- The chessboard rig -------------------------------------------------------------------------

struct Rig {
  cv::Mat k_left, d_left, k_right, d_right, r, t;  // X_right = R X_left + T
  double rms = 0;
};

const cv::Size kBoard(9, 6);

std::vector<int> BoardPairs() { return {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}; }
std::string Name(const char* side, int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s%02d.jpg", side, i);
  return buf;
}

bool Corners(const cv::Mat& image, std::vector<cv::Point2f>* corners) {
  if (!cv::findChessboardCorners(image, kBoard, *corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return false;
  cv::cornerSubPix(image, *corners, {11, 11}, {-1, -1},
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
  return true;
}

std::vector<cv::Point3f> BoardPoints() {
  std::vector<cv::Point3f> p;
  for (int y = 0; y < kBoard.height; ++y)
    for (int x = 0; x < kBoard.width; ++x) p.emplace_back(float(x), float(y), 0.f);  // one square = 1 unit
  return p;
}

const Rig& CalibratedRig() {
  static const Rig rig = [] {
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> left, right;
    cv::Size size;
    for (int i : BoardPairs()) {
      const cv::Mat l = Load(Name("left", i)), r = Load(Name("right", i));
      size = l.size();
      std::vector<cv::Point2f> cl, cr;
      if (!Corners(l, &cl) || !Corners(r, &cr)) continue;
      left.push_back(cl), right.push_back(cr), object.push_back(BoardPoints());
    }
    Rig rig;
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(object, left, size, rig.k_left, rig.d_left, rv, tv);
    cv::calibrateCamera(object, right, size, rig.k_right, rig.d_right, rv, tv);
    cv::Mat e, f;
    rig.rms = cv::stereoCalibrate(object, left, right, rig.k_left, rig.d_left, rig.k_right, rig.d_right, size, rig.r,
                                  rig.t, e, f, cv::CALIB_FIX_INTRINSIC);
    return rig;
  }();
  return rig;
}

PinholeCamera CameraOf(const cv::Mat& k, int width, int height, double near, double far) {
  PinholeCamera c;
  c.fx = k.at<double>(0, 0), c.fy = k.at<double>(1, 1), c.cx = k.at<double>(0, 2), c.cy = k.at<double>(1, 2);
  c.width = width, c.height = height, c.near = near, c.far = far;
  return c;
}

Pose RightPose(const Rig& rig) {
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    t[i] = rig.t.at<double>(i);
    for (int j = 0; j < 3; ++j) r(i, j) = rig.r.at<double>(i, j);
  }
  Pose pose;
  pose.rotation = Eigen::Quaterniond(r.transpose());
  pose.position = -r.transpose() * t;
  return pose;
}

// One board pair through the reconstruction, scored on the board.
Score BoardPair(int i, const ReconstructionOptions& options, std::string* report) {
  const Rig& rig = CalibratedRig();
  const cv::Mat l = Load(Name("left", i)), r = Load(Name("right", i));
  cv::Mat lu, ru;
  cv::undistort(l, lu, rig.k_left, rig.d_left, rig.k_left);
  cv::undistort(r, ru, rig.k_right, rig.d_right, rig.k_left);
  const PinholeCamera camera = CameraOf(rig.k_left, l.cols, l.rows, 2.0, 100.0);  // squares
  std::vector<cv::Point2f> corners;
  if (!Corners(l, &corners)) return {};
  cv::Mat rvec, tvec;
  cv::solvePnP(BoardPoints(), corners, rig.k_left, rig.d_left, rvec, tvec);
  cv::Mat rm;
  cv::Rodrigues(rvec, rm);
  const Eigen::Vector3d normal(rm.at<double>(0, 2), rm.at<double>(1, 2), rm.at<double>(2, 2));
  const Eigen::Vector3d origin(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  // The board's inner-corner quadrilateral in the undistorted left image.
  std::vector<cv::Point2f> outer = {corners[0], corners[kBoard.width - 1], corners.back(),
                                    corners[corners.size() - kBoard.width]}, undistorted;
  cv::undistortPoints(outer, undistorted, rig.k_left, rig.d_left, cv::noArray(), rig.k_left);
  const ReconstructionResult result = ReconstructPair(ToGray(lu), ToGray(ru), Pose{}, RightPose(rig), camera, options);
  *report = result.report.ToString();
  Score s;
  s.points = result.points.size();
  for (std::size_t k = 0; k < result.points.size(); ++k) {
    const Eigen::Vector3d& p = result.points[k];
    const Eigen::Vector2d px = camera.Project(p);
    if (cv::pointPolygonTest(undistorted, cv::Point2f(float(px.x()), float(px.y())), false) < 0) continue;
    const Eigen::Vector3d ray = p.normalized();
    ScorePoint(p, result.covariances[k], normal.dot(origin) / normal.dot(ray), &s);
  }
  return s;
}

TEST(RealPairsTest, TheChessboardRigCalibrates) {
  const Rig& rig = CalibratedRig();
  std::printf("stereo calibration RMS %.3f px, baseline %.3f squares\n", rig.rms, cv::norm(rig.t));
  EXPECT_LT(rig.rms, 1.0);
}

// Issue 13's bounds on hard images, for the default matcher (auto), the rectified path and the
// plane sweep (which auto runs only where a pair cannot be rectified; these can be): median
// relative depth error under 2 %, gross errors beyond 4 sigma under 0.2 % of the points scored, and
// enough points that the bounds say something. DIS alone is measured and printed, not held to
// them: on the board its coarse-to-fine flow locks onto the wrong period (docs/stereo.md).
void ExpectTrustworthy(const Score& s, ReconstructionOptions::Matcher matcher, std::size_t min_scored) {
  if (matcher == ReconstructionOptions::Matcher::kDis) return;
  EXPECT_GE(s.scored, min_scored) << ToString(matcher);
  EXPECT_LT(s.Median(), 0.02) << ToString(matcher);
  EXPECT_LT(s.ConfidentRate(), 0.002) << ToString(matcher);
}

constexpr ReconstructionOptions::Matcher kMatchers[] = {ReconstructionOptions::Matcher::kAuto,
                                                        ReconstructionOptions::Matcher::kDis,
                                                        ReconstructionOptions::Matcher::kSgbm,
                                                        ReconstructionOptions::Matcher::kSweep};

// Without the uniqueness check along the epipolar line, 10.5 % of auto's points on the board were
// confident gross errors one or two periods off.
TEST(RealPairsTest, ChessboardPointsLieOnTheBoard) {
  for (auto matcher : kMatchers) {
    ReconstructionOptions options;
    options.matcher = matcher;
    Score all;
    for (int i : BoardPairs()) {
      std::string report;
      const Score s = BoardPair(i, options, &report);
      std::printf("%s pair %02d: %zu points, %zu on the board, median %.4f, gross %.4f, confident %.4f\n",
                  ToString(matcher).c_str(), i, s.points, s.scored, s.Median(), s.GrossRate(), s.ConfidentRate());
      all.Add(s);
    }
    std::printf("%s: %zu points on the board, median %.4f, gross %.4f, confident %.4f\n", ToString(matcher).c_str(),
                all.scored, all.Median(), all.GrossRate(), all.ConfidentRate());
    ExpectTrustworthy(all, matcher, 1000);
  }
}

// ---- Middlebury Aloe ----------------------------------------------------------------------------

// aloeGT.png holds full-size disparities (8 bits, 0 = unknown); with that reading the median
// relative error is under 0.5 % (a wrong scale would show as tens of percent). Without the
// occlusion-boundary rule 1.7 % of auto's points were confident gross errors, 92 % of them within
// 7 pixels of a true depth edge.
TEST(RealPairsTest, AloePointsHaveTheirTrueDepth) {
  const cv::Mat l = Load("aloeL.jpg"), r = Load("aloeR.jpg"), gt = Load("aloeGT.png");
  cv::Mat lh, rh;
  cv::resize(l, lh, {}, 0.5, 0.5, cv::INTER_AREA);
  cv::resize(r, rh, {}, 0.5, 0.5, cv::INTER_AREA);
  // Middlebury 2006: f = 3740 px at full size; B = 160 mm.
  PinholeCamera camera;
  camera.fx = camera.fy = 3740.0 / 2;
  camera.cx = (lh.cols - 1) / 2.0, camera.cy = (lh.rows - 1) / 2.0;
  camera.width = lh.cols, camera.height = lh.rows;
  camera.near = 2.0, camera.far = 20.0;
  const double baseline = 0.16;
  Pose right;
  right.position = {baseline, 0, 0};
  for (auto matcher : kMatchers) {
    ReconstructionOptions options;
    options.matcher = matcher;
    const ReconstructionResult result = ReconstructPair(ToGray(lh), ToGray(rh), Pose{}, right, camera, options);
    Score s;
    s.points = result.points.size();
    for (std::size_t k = 0; k < result.points.size(); ++k) {
      const Eigen::Vector3d& p = result.points[k];
      const Eigen::Vector2d px = camera.Project(p);
      const int u = int(std::lround(px.x() * 2)), v = int(std::lround(px.y() * 2));  // full-size pixel
      if (u < 0 || v < 0 || u >= gt.cols || v >= gt.rows || gt.at<std::uint8_t>(v, u) == 0) continue;
      const double disparity = gt.at<std::uint8_t>(v, u) / 2.0;  // at half size
      const Eigen::Vector3d ray = p.normalized();
      const double depth = camera.fx * baseline / disparity;
      ScorePoint(p, result.covariances[k], depth / ray.z(), &s);
    }
    std::printf("aloe %s: %zu points, %zu scored, median %.4f, gross %.4f, confident %.4f\n  %s\n",
                ToString(matcher).c_str(), s.points, s.scored, s.Median(), s.GrossRate(), s.ConfidentRate(),
                result.report.ToString().c_str());
    ExpectTrustworthy(s, matcher, 3000);
  }
}

}  // namespace
}  // namespace scenic
