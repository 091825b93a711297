#include "paonav/host/fusion/orientation_filter.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "filter_base.h"
#include "filters.h"

namespace paonav::host {

const char* fusionKindName(FusionKind kind) {
  switch (kind) {
    case FusionKind::kMekf: return "mekf";
    case FusionKind::kPaper: return "paper";
    case FusionKind::kMarkerOnly: return "marker-only";
    case FusionKind::kImuOnly: return "imu-only";
  }
  return "?";
}

Result<FusionKind> parseFusionKind(std::string_view name) {
  for (FusionKind k : {FusionKind::kMekf, FusionKind::kPaper, FusionKind::kMarkerOnly, FusionKind::kImuOnly})
    if (name == fusionKindName(k)) return k;
  return Error(ErrorCode::kInvalidArgument,
               "unknown fusion '" + std::string(name) + "' (mekf, paper, marker-only, imu-only)");
}

Status validateQuat(const Quat& q, const char* what, double tol) {
  if (!q.coeffs().allFinite()) return Error(ErrorCode::kInvalidArgument, std::string(what) + " is not finite");
  const double n = q.norm();
  if (std::abs(n - 1.0) > tol)
    return Error(ErrorCode::kInvalidArgument, std::string(what) + " is not unit (norm " + std::to_string(n) + ")");
  return okStatus();
}

double qualityFrom(double sigmaDeg, bool optical) {
  // 1 at 0 deg, 0.5 at 1 deg, -> 0 beyond a few degrees; halved without an
  // optical fix because the IMU-only error is not observable.
  const double q = 1.0 / (1.0 + sigmaDeg * sigmaDeg);
  return std::clamp(optical ? q : 0.5 * q, 0.0, 1.0);
}

Status FilterBase::setCalibration(const Quat& qAI) {
  PAONAV_TRY(validateQuat(qAI, "calibration R_A_I"));
  qAI_ = qAI.normalized();
  reset();
  return okStatus();
}

void FilterBase::clearCalibration() {
  qAI_.reset();
  reset();
}

void FilterBase::reset() {
  valid_ = false;
  lastOpticalT_.reset();
  consecutiveRejected_ = 0;
  lastNis_ = 0.0;
  resetState();
}

Status FilterBase::propagate(TimeNs t, const std::optional<Quat>& qRI) {
  if (haveTime_ && t < t_)
    return Error(ErrorCode::kOutOfRange, "filter propagation to the past (" + std::to_string(nsToMs(t_ - t)) +
                                             " ms before the filter time)");
  if (qRI) PAONAV_TRY(validateQuat(*qRI, "IMU R_R_I"));
  const double dt = haveTime_ ? nsToSec(t - t_) : 0.0;
  const std::optional<Quat> q = qRI ? std::optional<Quat>(qRI->normalized()) : std::nullopt;
  prevQRI_ = qRI_;
  qRI_ = q;
  t_ = t;
  haveTime_ = true;
  if (valid_) doPropagate(dt, q);
  return okStatus();
}

Result<FusionUpdate> FilterBase::update(const MarkerObservation& z) {
  PAONAV_TRY(validateQuat(z.qCA, "marker R_C_A"));
  if (haveTime_ && z.t != t_)
    return Error(ErrorCode::kOutOfRange, "marker observation time differs from the filter time (propagate first)");
  if (!haveTime_) {
    t_ = z.t;
    haveTime_ = true;
  }
  FusionUpdate u;
  if (needsImu() && !qAI_) {
    u.reason = "no IMU-to-marker calibration";
    return u;
  }
  const Quat zq = z.qCA.normalized();
  const double sigma = deg2rad(z.sigmaDeg > 0.0 ? z.sigmaDeg : options_.markerSigmaDeg);
  if (!valid_ || consecutiveRejected_ >= options_.reinitAfterRejections) {
    std::string reason;
    if (!doInitialise(zq, sigma, &reason)) {
      u.reason = reason;
      return u;
    }
    const bool wasReinit = valid_;
    valid_ = true;
    consecutiveRejected_ = 0;
    u.accepted = true;
    u.initialised = true;
    u.reason = wasReinit ? "re-initialised after repeated innovation rejections" : "";
    lastOpticalT_ = t_;
    ++accepted_;
    lastNis_ = 0.0;
    return u;
  }
  if (ignoresMarker()) {
    u.reason = "imu-only ignores the marker after the initial alignment";
    return u;
  }
  u.nis = doNis(zq, sigma);
  lastNis_ = u.nis;
  if (!(u.nis <= options_.gateChi2)) {
    ++rejected_;
    ++consecutiveRejected_;
    u.gated = true;
    u.reason = "innovation NIS " + std::to_string(u.nis) + " > " + std::to_string(options_.gateChi2);
    return u;
  }
  doUpdate(zq, sigma);
  consecutiveRejected_ = 0;
  lastOpticalT_ = t_;
  ++accepted_;
  u.accepted = true;
  return u;
}

FilterEstimate FilterBase::estimate() const {
  FilterEstimate e;
  e.t = t_;
  e.valid = valid_;
  e.updatesAccepted = accepted_;
  e.updatesRejected = rejected_;
  e.lastNis = lastNis_;
  if (lastOpticalT_) {
    e.timeSinceOpticalS = nsToSec(t_ - *lastOpticalT_);
    e.optical = e.timeSinceOpticalS <= options_.opticalTimeoutS;
  }
  if (valid_) {
    fillEstimate(&e);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(e.covariance);
    e.sigmaDeg = rad2deg(std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff())));
    e.quality = qualityFrom(e.sigmaDeg, e.optical);
  }
  return e;
}

std::unique_ptr<OrientationFilter> makeOrientationFilter(const FusionOptions& options) {
  switch (options.kind) {
    case FusionKind::kMekf: return makeMekfFilter(options);
    case FusionKind::kPaper: return makePaperFilter(options);
    case FusionKind::kMarkerOnly: return makeMarkerOnlyFilter(options);
    case FusionKind::kImuOnly: return makeImuOnlyFilter(options);
  }
  return makeMekfFilter(options);
}

}  // namespace paonav::host
