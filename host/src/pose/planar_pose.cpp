#include "paonav/host/pose/planar_pose.h"

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace paonav::host {
namespace {

cv::Mat cameraMatrix(const CameraIntrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}

Pose poseFromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  const Vec3 r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  return {expQuat(r), Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2))};
}

}  // namespace

double reprojectionErrorPx(const Pose& T, const std::array<Eigen::Vector2d, 4>& corners, double markerSizeM,
                           const CameraIntrinsics& intrinsics) {
  const auto obj = markerCorners(markerSizeM);
  double sum = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    auto p = intrinsics.project(T.apply(obj[i]));
    if (!p) return std::numeric_limits<double>::infinity();
    sum += (*p - corners[i]).squaredNorm();
  }
  return std::sqrt(sum / 4.0);
}

Result<PlanarPoseResult> estimatePlanarPose(const std::array<Eigen::Vector2d, 4>& corners, double markerSizeM,
                                            const CameraIntrinsics& intrinsics,
                                            const std::optional<Quat>& predictedQCA,
                                            const PlanarPoseOptions& options) {
  if (!(markerSizeM > 0.0)) return Error(ErrorCode::kInvalidArgument, "marker size must be > 0 m");
  for (const auto& c : corners)
    if (!c.allFinite()) return Error(ErrorCode::kInvalidArgument, "marker corner is not finite");
  if (predictedQCA && !predictedQCA->coeffs().allFinite())
    return Error(ErrorCode::kInvalidArgument, "predicted R_C_A is not finite");

  // SOLVEPNP_IPPE_SQUARE wants exactly this object order, which is
  // markerCorners()' (aruco's) order.
  std::vector<cv::Point3d> obj;
  for (const Vec3& p : markerCorners(markerSizeM)) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> img;
  for (const auto& c : corners) img.emplace_back(c.x(), c.y());
  cv::Mat dist(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) dist.at<double>(i) = intrinsics.dist[static_cast<size_t>(i)];

  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat errs;
  int n = 0;
  try {
    n = cv::solvePnPGeneric(obj, img, cameraMatrix(intrinsics), dist, rvecs, tvecs, false,
                            cv::SOLVEPNP_IPPE_SQUARE, cv::noArray(), cv::noArray(), errs);
  } catch (const cv::Exception& e) {
    return Error(ErrorCode::kDegenerate, std::string("IPPE failed: ") + e.what());
  }
  if (n < 1) return Error(ErrorCode::kDegenerate, "IPPE returned no pose for the marker corners");

  PlanarPoseResult r;
  r.count = std::min(n, 2);
  for (int i = 0; i < r.count; ++i) {
    PoseSolution s;
    s.cameraMarker = poseFromRvecTvec(rvecs[static_cast<size_t>(i)], tvecs[static_cast<size_t>(i)]);
    // Our own RMS with the full distortion model, so both errors are
    // computed the same way whatever OpenCV reports.
    s.reprojectionErrorPx = reprojectionErrorPx(s.cameraMarker, corners, markerSizeM, intrinsics);
    r.solutions[static_cast<size_t>(i)] = s;
  }
  if (r.count == 2 && r.solutions[1].reprojectionErrorPx < r.solutions[0].reprojectionErrorPx)
    std::swap(r.solutions[0], r.solutions[1]);

  r.chosen = 0;
  r.hadPrediction = predictedQCA.has_value();
  if (r.hadPrediction) {
    const double e0 = rad2deg(angleBetween(r.solutions[0].cameraMarker.q, *predictedQCA));
    const double e1 = r.count == 2 ? rad2deg(angleBetween(r.solutions[1].cameraMarker.q, *predictedQCA))
                                   : std::numeric_limits<double>::infinity();
    r.chosen = e1 < e0 ? 1 : 0;
    r.choseByPrediction = r.chosen == 1;
    r.predictionErrorDeg = r.chosen == 0 ? e0 : e1;
    r.otherPredictionErrorDeg = r.chosen == 0 ? e1 : e0;
  }
  const double chosenErr = r.solutions[static_cast<size_t>(r.chosen)].reprojectionErrorPx;
  if (r.count == 2) {
    const double otherErr = r.solutions[static_cast<size_t>(1 - r.chosen)].reprojectionErrorPx;
    r.ippeRatio = otherErr / std::max(chosenErr, 1e-9);
  } else {
    r.ippeRatio = std::numeric_limits<double>::infinity();
  }
  r.ambiguous = r.ippeRatio < options.minIppeRatio;
  if (r.ambiguous && r.hadPrediction) {
    r.resolvedByPrediction =
        r.predictionErrorDeg <= options.maxPredictionErrorDeg &&
        r.otherPredictionErrorDeg >= options.minPredictionRatio * std::max(r.predictionErrorDeg, 0.5);
  }
  r.poor = chosenErr > options.maxReprojectionErrorPx;
  return r;
}

}  // namespace paonav::host
