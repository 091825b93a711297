// The two single-sensor baselines of the validation study:
//   marker-only: R_C_A as a random walk corrected by the marker (no IMU at all);
//   imu-only:    the IMU mapped into C with the alignment of the first fix, the
//                marker ignored afterwards (what the IMU alone would have said).

#include <cmath>

#include <Eigen/Dense>

#include "filter_base.h"
#include "filters.h"

namespace paonav::host {
namespace {

class MarkerOnlyFilter final : public FilterBase {
 public:
  explicit MarkerOnlyFilter(const FusionOptions& o) : FilterBase(o) {}
  bool needsImu() const override { return false; }
  std::unique_ptr<OrientationFilter> clone() const override { return std::make_unique<MarkerOnlyFilter>(*this); }

 protected:
  void resetState() override {
    q_ = Quat::Identity();
    P_ = Mat3::Identity();
  }
  void doPropagate(double dt, const std::optional<Quat>&) override {
    const double s = deg2rad(options_.markerOnlyRandomWalkDegPerSqrtS);
    P_ += s * s * dt * Mat3::Identity();
  }
  bool doInitialise(const Quat& z, const MarkerNoise& noise, std::string*) override {
    q_ = z;
    P_ = noise.covariance;
    return true;
  }
  double doNis(const Quat& z, const MarkerNoise& noise) const override {
    const Vec3 y = logQuat(z * q_.conjugate());
    return y.dot((P_ + noise.covariance).ldlt().solve(y));
  }
  void doUpdate(const Quat& z, const MarkerNoise& noise) override {
    const Vec3 y = logQuat(z * q_.conjugate());
    const Mat3 K = P_ * (P_ + noise.covariance).inverse();
    q_ = (expQuat(K * y) * q_).normalized();
    P_ = (Mat3::Identity() - K) * P_;
    P_ = 0.5 * (P_ + P_.transpose());
  }
  void fillEstimate(FilterEstimate* e) const override {
    e->qCA = q_;
    e->covariance = P_;
  }

 private:
  Quat q_ = Quat::Identity();
  Mat3 P_ = Mat3::Identity();
};

class ImuOnlyFilter final : public FilterBase {
 public:
  explicit ImuOnlyFilter(const FusionOptions& o) : FilterBase(o) {}
  std::unique_ptr<OrientationFilter> clone() const override { return std::make_unique<ImuOnlyFilter>(*this); }

 protected:
  void resetState() override {
    q_ = Quat::Identity();
    qCR_ = Quat::Identity();
    var_ = 0.0;
  }
  void doPropagate(double dt, const std::optional<Quat>& qRI) override {
    if (qRI) q_ = (qCR_ * (*qRI) * qAI_->conjugate()).normalized();
    const double s = deg2rad(options_.alignmentRandomWalkDegPerSqrtS);
    var_ += s * s * dt;
  }
  bool doInitialise(const Quat& z, const MarkerNoise& noise, std::string* reason) override {
    if (!qRI_) {
      *reason = "no IMU orientation at the frame time to initialise the alignment";
      return false;
    }
    q_ = z;
    qCR_ = (z * (*qAI_) * qRI_->conjugate()).normalized();
    const double sAbs = deg2rad(options_.imuAbsoluteSigmaDeg);
    var_ = noise.covariance.trace() / 3.0 + sAbs * sAbs;
    return true;
  }
  double doNis(const Quat&, const MarkerNoise&) const override { return 0.0; }
  void doUpdate(const Quat&, const MarkerNoise&) override {}
  bool ignoresMarker() const override { return true; }
  void fillEstimate(FilterEstimate* e) const override {
    e->qCA = q_;
    e->qCR = qCR_;
    e->covariance = var_ * Mat3::Identity();
    e->alignmentSigmaDeg = rad2deg(std::sqrt(var_));
  }

 private:
  Quat q_ = Quat::Identity();
  Quat qCR_ = Quat::Identity();
  double var_ = 0.0;
};

}  // namespace

std::unique_ptr<OrientationFilter> makeMarkerOnlyFilter(const FusionOptions& options) {
  return std::make_unique<MarkerOnlyFilter>(options);
}
std::unique_ptr<OrientationFilter> makeImuOnlyFilter(const FusionOptions& options) {
  return std::make_unique<ImuOnlyFilter>(options);
}

}  // namespace paonav::host
