#pragma once
// Rotations on SO(3) with Eigen. Naming follows DESIGN §2: R_a_b (and q_a_b)
// rotates a vector from frame b into frame a. Quaternions are Hamilton,
// stored (w, x, y, z); q and -q are the same rotation.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "paonav/common/result.h"

namespace paonav {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;
inline double deg2rad(double d) { return d * kRadPerDeg; }
inline double rad2deg(double r) { return r * kDegPerRad; }

// [v]x such that skew(a) * b = a.cross(b).
Mat3 skew(const Vec3& v);

// Exponential map: rotation vector (axis * angle, rad) -> rotation.
Mat3 expSO3(const Vec3& rotvec);
Quat expQuat(const Vec3& rotvec);

// Logarithm: rotation -> rotation vector (rad), angle in [0, pi]. Stable near
// 0 and near pi (where the axis is taken from the symmetric part).
Vec3 logSO3(const Mat3& R);
Vec3 logQuat(const Quat& q);

// Rotation angle between two rotations, rad, in [0, pi]; sign-invariant.
double angleBetween(const Quat& a, const Quat& b);
double angleOf(const Quat& q);

// q or -q, whichever is closer to ref (non-negative dot product).
Quat alignSign(const Quat& q, const Quat& ref);
// q or -q with w >= 0.
Quat canonical(const Quat& q);

// Spherical linear interpolation on the shorter arc; t in [0, 1] gives a at
// 0 and b at 1 (as rotations), extrapolates outside.
Quat slerp(const Quat& a, const Quat& b, double t);

// Rotation about a principal axis by an angle in radians.
Mat3 rotX(double rad);
Mat3 rotY(double rad);
Mat3 rotZ(double rad);

// Quaternion from raw components with validation: finite and |norm - 1| <= tol.
// The result is normalised.
Result<Quat> quatFromWxyz(double w, double x, double y, double z, double tol = 1e-3);

struct AverageOptions {
  // Samples farther than this from the running mean are dropped (rad);
  // <= 0 keeps every sample. Iterates until the inlier set is stable.
  double outlierRad = 0.0;
  int maxIterations = 5;
};

struct QuaternionAverage {
  Quat mean = Quat::Identity();
  int used = 0;            // samples that took part in the final mean
  double maxDevRad = 0.0;  // largest deviation of a used sample from the mean
  double rmsDevRad = 0.0;
};

// Markley's eigenvector average (the rotation minimising the sum of squared
// chordal distances), sign-invariant, optional weights and outlier rejection.
Result<QuaternionAverage> averageQuaternions(std::span<const Quat> qs,
                                             std::span<const double> weights = {},
                                             const AverageOptions& options = {});

// Nearest rotation matrix to M (polar decomposition via SVD, det = +1).
Mat3 nearestRotation(const Mat3& M);

}  // namespace paonav
