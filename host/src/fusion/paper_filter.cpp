// The published filter (paper eqs. 16-22), kept faithful as the reference:
// a linear Kalman filter on the four quaternion components with A = H = I.
//   prediction (16, 17):  q = R_C_R · q_IMU · R_A_I^T  (the IMU quaternion mapped
//                         into C; the previous state is discarded),  P = P + Q dt
//   update (18-22):       y = q_marker - q, S = P + R, K = P S^-1, q = q + K y,
//                         P = (I - K) P;  no update when the marker is not found.
// Two additions the paper leaves implicit: q_marker's sign is aligned with q
// before the innovation (q and -q are one rotation) and q is normalised after
// the update. R_C_R is fixed at the first optical fix, as the paper's mapping
// is: IMU yaw drift after that is not corrected (mekf does).
// Its R is a scalar, as printed: the observation's isotropic sigma (the
// per-frame covariance is mekf's and marker-only's).
// The gate uses y^T S^-1 y; for small errors y lies in the 3-D tangent of the
// unit sphere, so the 3-dof bound applies.

#include <cmath>

#include <Eigen/Dense>

#include "filter_base.h"
#include "filters.h"

namespace paonav::host {
namespace {

using Mat4 = Eigen::Matrix4d;
using Vec4 = Eigen::Vector4d;

Vec4 wxyz(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }
Quat fromWxyz(const Vec4& v) { return Quat(v(0), v(1), v(2), v(3)).normalized(); }

class PaperFilter final : public FilterBase {
 public:
  explicit PaperFilter(const FusionOptions& o) : FilterBase(o) {}
  std::unique_ptr<OrientationFilter> clone() const override { return std::make_unique<PaperFilter>(*this); }

 protected:
  void resetState() override {
    q_ = Quat::Identity();
    qCR_ = Quat::Identity();
    P_ = Mat4::Identity();
  }

  void doPropagate(double dt, const std::optional<Quat>& qRI) override {
    if (qRI) q_ = alignSign((qCR_ * (*qRI) * qAI_->conjugate()).normalized(), q_);
    P_ += options_.paperProcessNoisePerS * dt * Mat4::Identity();
  }

  bool doInitialise(const Quat& z, const MarkerNoise& noise, std::string* reason) override {
    if (!qRI_) {
      *reason = "no IMU orientation at the frame time to initialise the mapping";
      return false;
    }
    q_ = z;
    qCR_ = (z * (*qAI_) * qRI_->conjugate()).normalized();
    P_ = componentVariance(noise.sigmaRad) * Mat4::Identity();
    return true;
  }

  double doNis(const Quat& z, const MarkerNoise& noise) const override {
    const Vec4 y = wxyz(alignSign(z, q_)) - wxyz(q_);
    const Mat4 S = P_ + componentVariance(noise.sigmaRad) * Mat4::Identity();
    return y.dot(S.ldlt().solve(y));
  }

  void doUpdate(const Quat& z, const MarkerNoise& noise) override {
    const Vec4 y = wxyz(alignSign(z, q_)) - wxyz(q_);                  // (18)
    const Mat4 S = P_ + componentVariance(noise.sigmaRad) * Mat4::Identity();    // (19)
    const Mat4 K = P_ * S.inverse();                                    // (20)
    q_ = fromWxyz(wxyz(q_) + K * y);                                    // (21) + normalise
    P_ = (Mat4::Identity() - K) * P_;                                   // (22)
  }

  void fillEstimate(FilterEstimate* e) const override {
    e->qCA = q_;
    e->qCR = qCR_;
    // A small rotation dtheta changes the components by dtheta/2: the
    // attitude covariance is 4x the vector part's.
    e->covariance = 4.0 * P_.bottomRightCorner<3, 3>();
    e->alignmentSigmaDeg = 0.0;
  }

 private:
  // A rotation error of sigma rad moves the quaternion components by sigma/2.
  static double componentVariance(double sigmaRad) { return 0.25 * sigmaRad * sigmaRad; }

  Quat q_ = Quat::Identity();
  Quat qCR_ = Quat::Identity();
  Mat4 P_ = Mat4::Identity();
};

}  // namespace

std::unique_ptr<OrientationFilter> makePaperFilter(const FusionOptions& options) {
  return std::make_unique<PaperFilter>(options);
}

}  // namespace paonav::host
