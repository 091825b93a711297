#include "paonav/host/calibration/hand_eye.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Dense>

#include "paonav/common/geometry.h"

namespace paonav::host {
namespace {

Mat3 buildM(std::span<const Vec3> a, std::span<const Vec3> b) {
  Mat3 M = Mat3::Zero();
  for (size_t j = 0; j < a.size(); ++j) M += b[j] * a[j].transpose();
  return M;
}

// (M^T M)^(-1/2) from the eigen-decomposition M^T M = U V U^T.
Result<Mat3> inverseSqrtMtM(const Mat3& M) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(M.transpose() * M);
  const Vec3 v = es.eigenvalues();
  if (!(v.minCoeff() > 1e-18)) return Error(ErrorCode::kDegenerate, "M^T M is singular: rotation axes do not span 3-D");
  const Mat3 U = es.eigenvectors();
  return Mat3(U * v.cwiseSqrt().cwiseInverse().asDiagonal() * U.transpose());
}

struct Motion {
  size_t i, j;
  Vec3 a, b;
};

std::vector<Motion> motionsOf(std::span<const HandEyePair> pairs, double minMotionRad, long skip) {
  std::vector<Motion> out;
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (static_cast<long>(i) == skip) continue;
    for (size_t j = i + 1; j < pairs.size(); ++j) {
      if (static_cast<long>(j) == skip) continue;
      const Quat dA = pairs[i].qCA.conjugate() * pairs[j].qCA;
      const Quat dB = pairs[i].qRI.conjugate() * pairs[j].qRI;
      const Vec3 b = logQuat(dA), a = logQuat(dB);
      if (a.norm() < minMotionRad || b.norm() < minMotionRad) continue;
      out.push_back({i, j, a, b});
    }
  }
  return out;
}

Result<Mat3> solve(const std::vector<Motion>& ms, std::span<const HandEyePair> pairs, bool refine, long skip) {
  std::vector<Vec3> a, b;
  for (const Motion& m : ms) {
    a.push_back(m.a);
    b.push_back(m.b);
  }
  PAONAV_ASSIGN_OR_RETURN(const Mat3 X0, parkMartinRotation(a, b));
  if (!refine) return X0;
  std::vector<HandEyePair> kept;
  for (size_t k = 0; k < pairs.size(); ++k)
    if (static_cast<long>(k) != skip) kept.push_back(pairs[k]);
  return refineHandEye(kept, X0);
}

// Leave each pair out, re-solve: the leave-one-out spread and the jackknife
// standard error. The jackknife treats the pairs as the independent samples
// (each pair's pose noise is its own); the (n-1)/n factor undoes the overlap
// of the n solutions, which the plain leave-one-out RMS does not.
void jackknife(std::span<const HandEyePair> pairs, const HandEyeOptions& options, double minMotion, HandEyeResult* r) {
  std::vector<Quat> xs;
  double s2 = 0.0;
  r->leaveOneOutMaxDeg = 0.0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const std::vector<Motion> mk = motionsOf(pairs, minMotion, static_cast<long>(k));
    if (mk.size() < 3) continue;
    auto Xk = solve(mk, pairs, options.refine, static_cast<long>(k));
    if (!Xk.ok()) continue;
    const Quat qk = alignSign(Quat(*Xk).normalized(), r->qAI);
    const double e = rad2deg(angleBetween(qk, r->qAI));
    s2 += e * e;
    r->leaveOneOutMaxDeg = std::max(r->leaveOneOutMaxDeg, e);
    xs.push_back(qk);
  }
  const size_t n = xs.size();
  if (n < 3) {
    r->leaveOneOutMaxDeg = -1.0;
    return;
  }
  r->leaveOneOutRmsDeg = std::sqrt(s2 / static_cast<double>(n));
  auto mean = averageQuaternions(xs);
  const Quat xbar = mean.ok() ? mean->mean : r->qAI;
  Mat3 C = Mat3::Zero();
  for (const Quat& q : xs) {
    const Vec3 d = logQuat(q * xbar.conjugate());
    C += d * d.transpose();
  }
  C *= static_cast<double>(n - 1) / static_cast<double>(n);
  Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  r->standardErrorDeg = rad2deg(std::sqrt(std::max(0.0, C.trace())));
  r->standardErrorMaxAxisDeg = rad2deg(std::sqrt(std::max(0.0, es.eigenvalues()(2))));
}

}  // namespace

double axisSpreadOf(std::span<const Vec3> motions) {
  Mat3 S = Mat3::Zero();
  for (const Vec3& v : motions) S += v * v.transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(S);
  const Vec3 ev = es.eigenvalues();
  return ev(2) > 0.0 ? std::sqrt(std::max(0.0, ev(0)) / ev(2)) : 0.0;
}

Mat3 refineHandEye(std::span<const HandEyePair> pairs, const Mat3& X0, Mat3* qCROut, int iterations) {
  // min over X, Y of sum |R_C_A X - Y R_R_I|_F^2: each half-step is a
  // Procrustes problem with a closed form.
  Mat3 X = X0, Y = Mat3::Identity();
  for (int it = 0; it < iterations; ++it) {
    Mat3 SY = Mat3::Zero();
    for (const HandEyePair& p : pairs) SY += p.qCA.toRotationMatrix() * X * p.qRI.toRotationMatrix().transpose();
    Y = nearestRotation(SY);
    Mat3 SX = Mat3::Zero();
    for (const HandEyePair& p : pairs) SX += p.qCA.toRotationMatrix().transpose() * Y * p.qRI.toRotationMatrix();
    const Mat3 Xn = nearestRotation(SX);
    const double step = (Xn - X).norm();
    X = Xn;
    if (step < 1e-12) break;
  }
  if (qCROut) *qCROut = Y;
  return X;
}

Result<Mat3> parkMartinRotation(std::span<const Vec3> a, std::span<const Vec3> b) {
  if (a.size() != b.size() || a.size() < 2)
    return Error(ErrorCode::kInvalidArgument, "need at least two motion pairs of equal count");
  const Mat3 M = buildM(a, b);
  PAONAV_ASSIGN_OR_RETURN(const Mat3 inv, inverseSqrtMtM(M));
  Mat3 X = M * inv;
  if (X.determinant() < 0) return Error(ErrorCode::kDegenerate, "Park-Martin solution is a reflection");
  return nearestRotation(X);
}

Result<Mat3> paperEq15AsPrinted(std::span<const Vec3> a, std::span<const Vec3> b) {
  if (a.size() != b.size() || a.size() < 2)
    return Error(ErrorCode::kInvalidArgument, "need at least two motion pairs of equal count");
  const Mat3 M = buildM(a, b);
  PAONAV_ASSIGN_OR_RETURN(const Mat3 inv, inverseSqrtMtM(M));
  return Mat3(inv * M.transpose());
}

Result<HandEyeResult> calibrateHandEye(std::span<const HandEyePair> pairs, const HandEyeOptions& options) {
  if (static_cast<int>(pairs.size()) < options.minPairs)
    return Error(ErrorCode::kInvalidArgument, "calibration needs at least " + std::to_string(options.minPairs) +
                                                  " pairs, got " + std::to_string(pairs.size()));
  for (const HandEyePair& p : pairs)
    for (const Quat* q : {&p.qCA, &p.qRI})
      if (!q->coeffs().allFinite() || std::abs(q->norm() - 1.0) > 1e-2)
        return Error(ErrorCode::kInvalidArgument, "calibration pair with a non-finite or non-unit quaternion");

  const double minMotion = deg2rad(options.minMotionDeg);
  const std::vector<Motion> ms = motionsOf(pairs, minMotion, -1);
  if (ms.size() < 3)
    return Error(ErrorCode::kDegenerate, "only " + std::to_string(ms.size()) + " motions larger than " +
                                             std::to_string(options.minMotionDeg) +
                                             " deg between the pairs: move the marker more between poses");
  std::vector<Vec3> av, bv;
  for (const Motion& m : ms) {
    av.push_back(m.a);
    bv.push_back(m.b);
  }
  const Mat3 M = buildM(av, bv);
  Eigen::SelfAdjointEigenSolver<Mat3> es(M.transpose() * M);
  HandEyeResult r;
  r.pairs = static_cast<int>(pairs.size());
  r.motions = static_cast<int>(ms.size());
  r.minEigenvalue = es.eigenvalues()(0);
  r.conditioning = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / std::max(es.eigenvalues()(2), 1e-300));
  r.axisSpread = axisSpreadOf(av);
  if (r.axisSpread < options.minAxisSpread) {
    // Name the weakest direction in the marker frame (the b's are in A),
    // which is what the user holds.
    Mat3 B = Mat3::Zero();
    for (const Vec3& b : bv) B += b * b.transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> eb(B);
    const Vec3 w = eb.eigenvectors().col(0);
    int axis = 0;
    w.cwiseAbs().maxCoeff(&axis);
    return Error(ErrorCode::kDegenerate, "rotation axes are near-parallel (spread " + std::to_string(r.axisSpread) +
                                             " < " + std::to_string(options.minAxisSpread) +
                                             "): add poses rotated about the marker's " +
                                             std::string(1, static_cast<char>('x' + axis)) + " axis");
  }
  PAONAV_ASSIGN_OR_RETURN(const Mat3 X0, parkMartinRotation(av, bv));
  r.qAIParkMartin = Quat(X0).normalized();
  r.qAI = options.refine ? Quat(refineHandEye(pairs, X0)).normalized() : r.qAIParkMartin;

  double sum2 = 0.0;
  for (const Motion& m : ms) {
    const Quat dA = expQuat(m.b), dB = expQuat(m.a);
    const double e = rad2deg(angleBetween(dA * r.qAI, r.qAI * dB));
    sum2 += e * e;
    r.residualMaxDeg = std::max(r.residualMaxDeg, e);
  }
  r.residualRmsDeg = std::sqrt(sum2 / static_cast<double>(ms.size()));

  std::vector<Quat> cr;
  for (const HandEyePair& p : pairs) cr.push_back((p.qCA * r.qAI * p.qRI.conjugate()).normalized());
  if (auto avg = averageQuaternions(cr); avg.ok()) r.qCR = avg->mean;
  double p2 = 0.0;
  for (const HandEyePair& p : pairs) {
    const double e = rad2deg(angleBetween(p.qCA * r.qAI, r.qCR * p.qRI));
    p2 += e * e;
  }
  r.poseResidualRmsDeg = std::sqrt(p2 / static_cast<double>(pairs.size()));

  if (options.leaveOneOut && pairs.size() >= 4) jackknife(pairs, options, minMotion, &r);
  return r;
}

}  // namespace paonav::host
