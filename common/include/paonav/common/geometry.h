#pragma once
// Rigid transforms and the pinhole camera with OpenCV's distortion model, in
// Eigen so that firmware without OpenCV can use them.

#include <array>
#include <optional>

#include "paonav/common/rotation.h"

namespace paonav {

// T_a_b: x_a = q_a_b * x_b + t_a_b (t is the origin of b expressed in a).
struct Pose {
  Quat q = Quat::Identity();
  Vec3 t = Vec3::Zero();

  Vec3 apply(const Vec3& x) const { return q * x + t; }
  Pose inverse() const {
    const Quat qi = q.conjugate();
    return {qi, -(qi * t)};
  }
  Pose operator*(const Pose& o) const { return {(q * o.q).normalized(), q * o.t + t}; }
};

// Interpolates rotation by slerp and translation linearly; s in [0, 1].
Pose interpolate(const Pose& a, const Pose& b, double s);

// OpenCV camera model: fx, fy, cx, cy and distortion (k1, k2, p1, p2, k3).
struct CameraIntrinsics {
  int width = 1280;
  int height = 720;
  double fx = 1000.0;
  double fy = 1000.0;
  double cx = 640.0;
  double cy = 360.0;
  std::array<double, 5> dist{0, 0, 0, 0, 0};

  // Projects a point in the camera frame C (z forward); nullopt behind the camera.
  std::optional<Eigen::Vector2d> project(const Vec3& pC) const;
  bool inImage(const Eigen::Vector2d& px, double margin = 0.0) const;
  // Same camera at another resolution (scales focal lengths and centre).
  CameraIntrinsics scaled(int newWidth, int newHeight) const;
};

// Corners of a square marker of side s in its own frame A (OpenCV aruco
// order: top-left, top-right, bottom-right, bottom-left; z out of the face).
std::array<Vec3, 4> markerCorners(double sideM);

}  // namespace paonav
