#include "paonav/common/rotation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <sstream>

namespace paonav {

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Quat expQuat(const Vec3& rotvec) {
  const double theta = rotvec.norm();
  const double half = 0.5 * theta;
  // sin(half)/theta, with its Taylor series near zero.
  const double k = theta < 1e-8 ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  Quat q(std::cos(half), k * rotvec.x(), k * rotvec.y(), k * rotvec.z());
  q.normalize();
  return q;
}

Mat3 expSO3(const Vec3& rotvec) { return expQuat(rotvec).toRotationMatrix(); }

Vec3 logQuat(const Quat& qIn) {
  Quat q = canonical(qIn.normalized());
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;  // first order; exact at identity
  // atan2 is well conditioned over the whole range, unlike acos(w).
  const double theta = 2.0 * std::atan2(s, q.w());
  return v * (theta / s);
}

Vec3 logSO3(const Mat3& R) {
  // Going through the quaternion (Eigen uses Shepperd's method) keeps the
  // result stable near pi, where trace-based formulas lose the axis.
  return logQuat(Quat(R));
}

double angleOf(const Quat& q) { return logQuat(q).norm(); }

double angleBetween(const Quat& a, const Quat& b) {
  // atan2 of the relative rotation keeps full precision for tiny angles,
  // where acos(|a.b|) loses half the digits.
  const Quat d = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Quat alignSign(const Quat& q, const Quat& ref) {
  if (q.dot(ref) < 0.0) return Quat(-q.w(), -q.x(), -q.y(), -q.z());
  return q;
}

Quat canonical(const Quat& q) {
  if (q.w() < 0.0) return Quat(-q.w(), -q.x(), -q.y(), -q.z());
  return q;
}

Quat slerp(const Quat& a, const Quat& b, double t) {
  const Quat bb = alignSign(b, a);
  const Quat delta = a.conjugate() * bb;
  return (a * expQuat(t * logQuat(delta))).normalized();
}

Mat3 rotX(double rad) { return Eigen::AngleAxisd(rad, Vec3::UnitX()).toRotationMatrix(); }
Mat3 rotY(double rad) { return Eigen::AngleAxisd(rad, Vec3::UnitY()).toRotationMatrix(); }
Mat3 rotZ(double rad) { return Eigen::AngleAxisd(rad, Vec3::UnitZ()).toRotationMatrix(); }

Result<Quat> quatFromWxyz(double w, double x, double y, double z, double tol) {
  if (!std::isfinite(w) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
    return Error(ErrorCode::kInvalidArgument, "quaternion has a non-finite component");
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (std::abs(n - 1.0) > tol) {
    std::ostringstream os;
    os << "quaternion is not unit (norm " << n << ", tolerance " << tol << ")";
    return Error(ErrorCode::kInvalidArgument, os.str());
  }
  return Quat(w / n, x / n, y / n, z / n);
}

namespace {

QuaternionAverage markley(std::span<const Quat> qs, std::span<const double> w,
                          const std::vector<bool>& use) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  int used = 0;
  for (size_t i = 0; i < qs.size(); ++i) {
    if (!use[i]) continue;
    const Eigen::Vector4d v(qs[i].w(), qs[i].x(), qs[i].y(), qs[i].z());
    M += (w.empty() ? 1.0 : w[i]) * v * v.transpose();
    ++used;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  const Eigen::Vector4d e = es.eigenvectors().col(3);  // largest eigenvalue
  QuaternionAverage out;
  out.mean = canonical(Quat(e(0), e(1), e(2), e(3)).normalized());
  out.used = used;
  double sum2 = 0.0;
  for (size_t i = 0; i < qs.size(); ++i) {
    if (!use[i]) continue;
    const double d = angleBetween(qs[i], out.mean);
    out.maxDevRad = std::max(out.maxDevRad, d);
    sum2 += d * d;
  }
  out.rmsDevRad = used ? std::sqrt(sum2 / used) : 0.0;
  return out;
}

}  // namespace

Result<QuaternionAverage> averageQuaternions(std::span<const Quat> qs,
                                             std::span<const double> weights,
                                             const AverageOptions& options) {
  if (qs.empty()) return Error(ErrorCode::kInvalidArgument, "no quaternions to average");
  if (!weights.empty() && weights.size() != qs.size())
    return Error(ErrorCode::kInvalidArgument, "weights and quaternions differ in count");
  for (size_t i = 0; i < qs.size(); ++i) {
    if (!qs[i].coeffs().allFinite() || std::abs(qs[i].norm() - 1.0) > 1e-3)
      return Error(ErrorCode::kInvalidArgument,
                   "quaternion " + std::to_string(i) + " is not a finite unit quaternion");
    if (!weights.empty() && !(weights[i] >= 0.0 && std::isfinite(weights[i])))
      return Error(ErrorCode::kInvalidArgument, "weight " + std::to_string(i) + " is negative or not finite");
  }
  std::vector<bool> use(qs.size(), true);
  QuaternionAverage avg = markley(qs, weights, use);
  if (options.outlierRad <= 0.0) return avg;
  for (int it = 0; it < options.maxIterations; ++it) {
    bool changed = false;
    for (size_t i = 0; i < qs.size(); ++i) {
      const bool keep = angleBetween(qs[i], avg.mean) <= options.outlierRad;
      changed |= keep != use[i];
      use[i] = keep;
    }
    if (std::count(use.begin(), use.end(), true) == 0)
      return Error(ErrorCode::kDegenerate, "every quaternion was rejected as an outlier");
    if (!changed) break;
    avg = markley(qs, weights, use);
  }
  return avg;
}

Mat3 nearestRotation(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace paonav
