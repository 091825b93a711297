#pragma once
// The tracking reference taken at t0 (DESIGN §3 "Tracking", paper II.E):
// fragment cut, camera on the pelvis, marker on the fragment and seen.
//   R_A_P = (R_R_I(t0) R_A_I^T)^T R_R_P,   R_C_P = R_C_A(t0) R_A_P  (constant)
// and live, from the fused R_C_A(t):
//   dR_P = R_C_P^T R_C_A(t) R_C_A(t0)^T R_C_P,   n(t) = dR_P n(t0),
// with n(t0) the planned native acetabular axis in P; angles after Murray.

#include "paonav/common/acetabular.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"
#include "paonav/v1/state.pb.h"

namespace paonav::host {

struct HipPlan {
  Side side = Side::kRight;
  AnglePair nativeRadiographic{52.0, 12.0};  // degrees, pre-reorientation
};

class TrackingReference {
 public:
  // qRP: R_R_P from registration; qRIt0: R_R_I(t0); qAI: calibration R_A_I;
  // qCAt0: fused R_C_A(t0). Errors: kInvalidArgument for bad quaternions or angles.
  static Result<TrackingReference> create(const Quat& qRP, const Quat& qRIt0, const Quat& qAI, const Quat& qCAt0,
                                          const HipPlan& plan);
  // From the saved record (state file). Errors: kInvalidArgument / kCorrupt.
  static Result<TrackingReference> fromRecord(const v1::TrackingReferenceRecord& record);
  // Fills format, side, native angles, q_c_p, q_a_p, q_c_a_t0 (the caller
  // adds marker id, creation time and target).
  void toRecord(v1::TrackingReferenceRecord* record) const;

  const Quat& qCP() const { return qCP_; }      // R_C_P
  const Quat& qAP() const { return qAP_; }      // R_A_P at t0
  const Quat& qCAt0() const { return qCAt0_; }  // R_C_A(t0)
  const HipPlan& plan() const { return plan_; }
  const Vec3& nativeAxisP() const { return n0_; }  // n(t0) in P

  // dR_P for the fused R_C_A(t).
  Quat fragmentRotationP(const Quat& qCA) const;
  // n(t) in P, unit.
  Vec3 axisP(const Quat& qCA) const;
  // Radiographic, operative and anatomic angles of n(t), degrees.
  Result<AcetabularOrientation> angles(const Quat& qCA) const;

 private:
  Quat qCP_ = Quat::Identity(), qAP_ = Quat::Identity(), qCAt0_ = Quat::Identity();
  HipPlan plan_;
  Vec3 n0_ = Vec3::UnitZ();
};

}  // namespace paonav::host
