#include "paonav/common/geometry.h"

namespace paonav {

Pose interpolate(const Pose& a, const Pose& b, double s) {
  return {slerp(a.q, b.q, s), a.t + s * (b.t - a.t)};
}

std::optional<Eigen::Vector2d> CameraIntrinsics::project(const Vec3& p) const {
  if (p.z() <= 1e-6) return std::nullopt;
  const double x = p.x() / p.z();
  const double y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const auto [k1, k2, p1, p2, k3] = dist;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return Eigen::Vector2d(fx * xd + cx, fy * yd + cy);
}

bool CameraIntrinsics::inImage(const Eigen::Vector2d& px, double margin) const {
  return px.x() >= margin && px.y() >= margin && px.x() <= width - 1 - margin && px.y() <= height - 1 - margin;
}

CameraIntrinsics CameraIntrinsics::scaled(int newWidth, int newHeight) const {
  CameraIntrinsics c = *this;
  const double sx = static_cast<double>(newWidth) / width;
  const double sy = static_cast<double>(newHeight) / height;
  c.width = newWidth;
  c.height = newHeight;
  c.fx *= sx;
  c.fy *= sy;
  // Pixel centres: (c + 0.5) scales, so the principal point maps accordingly.
  c.cx = (cx + 0.5) * sx - 0.5;
  c.cy = (cy + 0.5) * sy - 0.5;
  return c;
}

std::array<Vec3, 4> markerCorners(double s) {
  const double h = s / 2;
  return {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)};
}

}  // namespace paonav
