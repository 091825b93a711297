#include "paonav/host/tracking/tracking_reference.h"

#include <cmath>

#include "paonav/common/proto_util.h"
#include "paonav/host/fusion/orientation_filter.h"

namespace paonav::host {
namespace {

constexpr uint32_t kRecordFormat = 1;

Status validatePlan(const HipPlan& p) {
  const AnglePair& a = p.nativeRadiographic;
  if (!std::isfinite(a.inclinationDeg) || !std::isfinite(a.anteversionDeg) || a.inclinationDeg < 0 ||
      a.inclinationDeg > 90 || a.anteversionDeg < -90 || a.anteversionDeg > 90)
    return Error(ErrorCode::kInvalidArgument, "planned native angles out of range (RI 0..90, RA -90..90 deg)");
  return okStatus();
}

}  // namespace

Result<TrackingReference> TrackingReference::create(const Quat& qRP, const Quat& qRIt0, const Quat& qAI,
                                                    const Quat& qCAt0, const HipPlan& plan) {
  PAONAV_TRY(validateQuat(qRP, "registration R_R_P"));
  PAONAV_TRY(validateQuat(qRIt0, "IMU R_R_I(t0)"));
  PAONAV_TRY(validateQuat(qAI, "calibration R_A_I"));
  PAONAV_TRY(validateQuat(qCAt0, "marker R_C_A(t0)"));
  PAONAV_TRY(validatePlan(plan));
  TrackingReference r;
  const Quat qRA = (qRIt0.normalized() * qAI.normalized().conjugate()).normalized();  // R_R_A(t0)
  r.qAP_ = (qRA.conjugate() * qRP.normalized()).normalized();
  r.qCAt0_ = qCAt0.normalized();
  r.qCP_ = (r.qCAt0_ * r.qAP_).normalized();
  r.plan_ = plan;
  r.n0_ = axisFromRadiographic(plan.side, plan.nativeRadiographic);
  return r;
}

Result<TrackingReference> TrackingReference::fromRecord(const v1::TrackingReferenceRecord& rec) {
  if (rec.format() != kRecordFormat)
    return Error(ErrorCode::kCorrupt, "tracking reference record format " + std::to_string(rec.format()) +
                                          " (expected " + std::to_string(kRecordFormat) + ")");
  HipPlan plan;
  if (rec.side() == v1::HIP_SIDE_LEFT) plan.side = Side::kLeft;
  else if (rec.side() == v1::HIP_SIDE_RIGHT) plan.side = Side::kRight;
  else return Error(ErrorCode::kCorrupt, "tracking reference record has no hip side");
  plan.nativeRadiographic = {rec.native_inclination_deg(), rec.native_anteversion_deg()};
  PAONAV_TRY(validatePlan(plan));
  PAONAV_ASSIGN_OR_RETURN(const Quat qCP, fromProto(rec.q_c_p()));
  PAONAV_ASSIGN_OR_RETURN(const Quat qAP, fromProto(rec.q_a_p()));
  PAONAV_ASSIGN_OR_RETURN(const Quat qCAt0, fromProto(rec.q_c_a_t0()));
  // The three are redundant (R_C_P = R_C_A(t0) R_A_P): a record that
  // disagrees with itself was edited or corrupted.
  if (rad2deg(angleBetween(qCP, qCAt0 * qAP)) > 0.01)
    return Error(ErrorCode::kCorrupt, "tracking reference record is inconsistent (R_C_P != R_C_A(t0) R_A_P)");
  TrackingReference r;
  r.qCP_ = qCP;
  r.qAP_ = qAP;
  r.qCAt0_ = qCAt0;
  r.plan_ = plan;
  r.n0_ = axisFromRadiographic(plan.side, plan.nativeRadiographic);
  return r;
}

void TrackingReference::toRecord(v1::TrackingReferenceRecord* rec) const {
  rec->set_format(kRecordFormat);
  rec->set_side(plan_.side == Side::kLeft ? v1::HIP_SIDE_LEFT : v1::HIP_SIDE_RIGHT);
  rec->set_native_inclination_deg(plan_.nativeRadiographic.inclinationDeg);
  rec->set_native_anteversion_deg(plan_.nativeRadiographic.anteversionDeg);
  toProto(qCP_, rec->mutable_q_c_p());
  toProto(qAP_, rec->mutable_q_a_p());
  toProto(qCAt0_, rec->mutable_q_c_a_t0());
}

Quat TrackingReference::fragmentRotationP(const Quat& qCA) const {
  return (qCP_.conjugate() * qCA.normalized() * qCAt0_.conjugate() * qCP_).normalized();
}

Vec3 TrackingReference::axisP(const Quat& qCA) const { return (fragmentRotationP(qCA) * n0_).normalized(); }

Result<AcetabularOrientation> TrackingReference::angles(const Quat& qCA) const {
  PAONAV_TRY(validateQuat(qCA, "fused R_C_A"));
  return orientationFromAxis(plan_.side, axisP(qCA));
}

}  // namespace paonav::host
