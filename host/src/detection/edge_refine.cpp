#include "edge_refine.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

namespace paonav::host {
namespace {

// Bilinear sample; the caller keeps (x, y) at least one pixel inside.
double sample(const cv::Mat& g, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const uint8_t* r0 = g.ptr<uint8_t>(y0);
  const uint8_t* r1 = g.ptr<uint8_t>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

struct Line {
  Eigen::Vector2d point, dir;  // dir unit
};

// Total least squares line through the points (their mean, principal axis).
Line fitLine(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  return {mean, es.eigenvectors().col(1).normalized()};
}

bool intersect(const Line& a, const Line& b, Eigen::Vector2d* out) {
  Eigen::Matrix2d m;
  m << a.dir, -b.dir;
  if (std::abs(m.determinant()) < 1e-3) return false;  // near-parallel sides
  const Eigen::Vector2d s = m.colPivHouseholderQr().solve(b.point - a.point);
  *out = a.point + s.x() * a.dir;
  return true;
}

}  // namespace

bool refineCornersFromEdges(const cv::Mat& gray, int bits, MarkerCornersPx* corners) {
  const MarkerCornersPx& c = *corners;
  const Eigen::Vector2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  double side = 0.0;
  for (size_t i = 0; i < 4; ++i) side += (c[(i + 1) % 4] - c[i]).norm() / 4.0;
  const double cell = side / (bits + 2);
  // The profile spans the edge's blur and the start estimate's error, and
  // stays within the black border cell inside and the quiet zone outside.
  const double reach = std::clamp(0.45 * cell, 2.0, 5.0);
  if (cell < 4.0) return false;
  constexpr double kStep = 0.5;  // px; the crossing is interpolated between samples
  const int steps = static_cast<int>(2 * reach / kStep) + 1;
  const double margin = reach + 2.0;
  std::vector<double> profile(static_cast<size_t>(steps));
  // Edge points of side i (from corner i to i + 1), and where along it.
  std::array<std::vector<std::pair<double, Eigen::Vector2d>>, 4> edges;
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = c[i], b = c[(i + 1) % 4];
    const double len = (b - a).norm();
    const Eigen::Vector2d d = (b - a) / len;
    Eigen::Vector2d n(-d.y(), d.x());
    if (n.dot(0.5 * (a + b) - centre) < 0) n = -n;  // outward, towards the quiet zone
    // Away from the corners, where the other side's edge bends the profile.
    const int samples = std::clamp(static_cast<int>(len / 3.0), 8, 40);
    for (int k = 0; k < samples; ++k) {
      const double s = len * (0.12 + 0.76 * (k + 0.5) / samples);
      const Eigen::Vector2d p = a + s * d;
      if (p.x() < margin || p.y() < margin || p.x() > gray.cols - 1 - margin || p.y() > gray.rows - 1 - margin)
        return false;
      for (int j = 0; j < steps; ++j) {
        const Eigen::Vector2d q = p + (-reach + j * kStep) * n;
        profile[static_cast<size_t>(j)] = sample(gray, q.x(), q.y());
      }
      const int quarter = std::max(1, steps / 4);
      double dark = 0.0, light = 0.0;
      for (int j = 0; j < quarter; ++j) {
        dark += profile[static_cast<size_t>(j)];
        light += profile[static_cast<size_t>(steps - 1 - j)];
      }
      dark /= quarter;
      light /= quarter;
      if (light - dark < 20.0) continue;  // no edge here (occluded, glare)
      const double half = 0.5 * (dark + light);
      // The crossing nearest the profile's middle (the start estimate).
      double best = 1e9;
      for (int j = 0; j + 1 < steps; ++j) {
        const double v0 = profile[static_cast<size_t>(j)], v1 = profile[static_cast<size_t>(j + 1)];
        if ((v0 - half) * (v1 - half) > 0 || v0 == v1) continue;
        const double t = -reach + (j + (half - v0) / (v1 - v0)) * kStep;
        if (std::abs(t) < std::abs(best)) best = t;
      }
      if (best < 1e8) edges[i].emplace_back(s / len, p + best * n);
    }
  }
  MarkerCornersPx out;
  for (size_t i = 0; i < 4; ++i) {
    // Corner i joins side i - 1 (its end) and side i (its start).
    const auto& before = edges[(i + 3) % 4];
    const auto& after = edges[i];
    std::vector<Eigen::Vector2d> pb, pa;
    for (const auto& [f, p] : before)
      if (f >= 0.5) pb.push_back(p);
    for (const auto& [f, p] : after)
      if (f <= 0.5) pa.push_back(p);
    if (pb.size() < 3 || pa.size() < 3) return false;
    if (!intersect(fitLine(pb), fitLine(pa), &out[i])) return false;
    if ((out[i] - c[i]).norm() > 2.0 * reach) return false;  // not the same corner
  }
  *corners = out;
  return true;
}

}  // namespace paonav::host
