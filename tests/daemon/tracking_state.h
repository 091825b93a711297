#pragma once
// A saved tracking session (calibration, registration, t0) in a state
// directory, as paonavd leaves it behind: for tests of a daemon that starts
// with tracking resumed.

#include <gtest/gtest.h>

#include <filesystem>

#include "paonav/common/clock.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/rotation.h"
#include "paonav/daemon/state_store.h"
#include "paonav/host/tracking/tracking_reference.h"

namespace paonav::daemon::test {

// Records a tracking session could have left behind, signed with the state
// directory's host key (created here, read by the daemon).
inline void writeTrackingState(const std::filesystem::path& dir) {
  auto s = StateStore::open(dir, {});
  ASSERT_TRUE(s.ok()) << s.error().describe();
  const Quat qAI(expSO3(Vec3(0.3, -0.2, 2.0)));
  v1::CalibrationRecord cal;
  cal.mutable_result()->set_marker_id("7");
  cal.set_created_unix_s(unixSeconds() - 3600);
  toProto(qAI, cal.mutable_result()->mutable_q_a_i());
  ASSERT_TRUE(s->saveCalibration(cal).ok());
  v1::RegistrationRecord reg;
  reg.set_marker_id("7");
  reg.set_created_unix_s(unixSeconds() - 600);
  reg.set_calibration_digest(StateStore::digest(cal));
  const Quat qRP(expSO3(Vec3(-0.2, 0.1, 0.7)));
  toProto(qRP, reg.mutable_result()->mutable_q_r_p());
  ASSERT_TRUE(s->saveRegistration(reg).ok());
  auto ref = host::TrackingReference::create(qRP, Quat(expSO3(Vec3(0.1, 0.2, 0.3))), qAI,
                                             Quat(expSO3(Vec3(2.4, -0.3, 0.5))), host::HipPlan{Side::kLeft, {48, 9}});
  ASSERT_TRUE(ref.ok());
  v1::TrackingReferenceRecord rec;
  ref->toRecord(&rec);
  rec.set_marker_id("7");
  rec.set_created_unix_s(unixSeconds() - 60);
  rec.set_calibration_digest(StateStore::digest(cal));
  rec.set_registration_digest(StateStore::digest(reg));
  ASSERT_TRUE(s->saveTracking(rec).ok());
}

}  // namespace paonav::daemon::test
