// APP registration from a still IMU window and the tracking reference at t0,
// checked against the scenario's ground truth (Scenario::acetabularOrientation).

#include <gtest/gtest.h>

#include "paonav/common/scenario.h"
#include "paonav/host/registration/app_registration.h"
#include "paonav/host/tracking/tracking_reference.h"

namespace paonav::host {
namespace {

std::vector<ImuMeasurement> imuWindow(const Scenario& sc, TimeNs from, TimeNs to, int calib = 3) {
  std::vector<ImuMeasurement> out;
  for (TimeNs t = from; t <= to; t += 10 * kNsPerMs) {
    const ImuReading r = sc.imuReading(t);
    if (!out.empty() && r.t <= out.back().t) continue;
    ImuMeasurement m;
    m.t = r.t;
    m.qRI = r.qRI;
    m.angularRateI = r.angularRateI;
    m.calibSys = m.calibGyro = m.calibAccel = calib;
    out.push_back(m);
  }
  return out;
}

TEST(AppRegistration, RecoversTheAppOrientationInTheImuReference) {
  const Scenario sc = Scenario::builtIn();
  const Phase* reg = sc.findPhase("registration");
  ASSERT_NE(reg, nullptr);
  const auto w = imuWindow(sc, reg->end - 2 * kNsPerSec, reg->end - 100 * kNsPerMs);
  auto r = registerApp(w, sc.spec().qAI);
  ASSERT_TRUE(r.ok()) << r.error().describe();
  const GroundTruth g = sc.truth(reg->mid());
  const Quat trueRP = g.qRW * sc.spec().qWP;  // R_R_P = R_R_W R_W_P
  EXPECT_LT(rad2deg(angleBetween(r->qRP, trueRP)), 0.3);
  EXPECT_LT(r->motionDeg, 0.5);
  EXPECT_GE(r->samples, 150);
  EXPECT_LT(r->rmsDeviationDeg, 0.2);
}

TEST(AppRegistration, RefusesWithAReasonWhenMovingShortUncalibratedOrUncalibratedImu) {
  const Scenario sc = Scenario::builtIn();
  const Phase* move = sc.findPhase("calibration-move-3");
  const auto moving = imuWindow(sc, move->start - 300 * kNsPerMs, move->end + 300 * kNsPerMs);
  auto r = registerApp(moving, sc.spec().qAI);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kPrecondition);
  EXPECT_NE(r.error().message.find("moved"), std::string::npos) << r.error().message;

  const Phase* reg = sc.findPhase("registration");
  const auto shortW = imuWindow(sc, reg->mid(), reg->mid() + 500 * kNsPerMs);
  EXPECT_NE(registerApp(shortW, sc.spec().qAI).error().message.find("too short"), std::string::npos);
  const auto poorCal = imuWindow(sc, reg->mid() - kNsPerSec, reg->mid() + kNsPerSec, 1);
  EXPECT_NE(registerApp(poorCal, sc.spec().qAI).error().message.find("not calibrated"), std::string::npos);
  const auto good = imuWindow(sc, reg->mid() - kNsPerSec, reg->mid() + kNsPerSec);
  EXPECT_NE(registerApp(good, std::nullopt).error().message.find("calibration"), std::string::npos);
  auto bad = good;
  bad[10].qRI = Quat(0.3, 0, 0, 0);
  EXPECT_EQ(registerApp(bad, sc.spec().qAI).error().code, ErrorCode::kInvalidArgument);
  auto unordered = good;
  std::swap(unordered[3], unordered[4]);
  EXPECT_EQ(registerApp(unordered, sc.spec().qAI).error().code, ErrorCode::kInvalidArgument);
}

TrackingReference referenceFromScenario(const Scenario& sc) {
  const Phase* reg = sc.findPhase("registration");
  const auto w = imuWindow(sc, reg->end - 2 * kNsPerSec, reg->end - 100 * kNsPerMs);
  const RegistrationResult r = registerApp(w, sc.spec().qAI).value();
  const TimeNs t0 = sc.trackingStart();
  HipPlan plan{sc.spec().plan.side, sc.spec().plan.nativeRadiographic};
  return TrackingReference::create(r.qRP, sc.imuReading(t0).qRI, sc.spec().qAI, sc.truth(t0).cameraMarker.q, plan)
      .value();
}

TEST(TrackingReference, AnglesFollowTheScenarioTruthThroughTheReorientations) {
  const Scenario sc = Scenario::builtIn();
  const TrackingReference ref = referenceFromScenario(sc);
  // R_C_P is constant: the camera is rigid to the pelvis.
  EXPECT_LT(rad2deg(angleBetween(ref.qCP(), sc.spec().camInPelvis.q.conjugate())), 0.3);
  double worst = 0.0;
  for (const Phase* p : sc.phasesOfKind(PhaseKind::kReorientHold)) {
    const TimeNs t = p->mid();
    const auto ours = ref.angles(sc.truth(t).cameraMarker.q);
    ASSERT_TRUE(ours.ok());
    const AcetabularOrientation truth = sc.acetabularOrientation(t);
    for (const auto& [a, b] : {std::pair{ours->radiographic, truth.radiographic},
                               std::pair{ours->operative, truth.operative}, std::pair{ours->anatomic, truth.anatomic}}) {
      worst = std::max({worst, std::abs(a.inclinationDeg - b.inclinationDeg), std::abs(a.anteversionDeg - b.anteversionDeg)});
    }
  }
  std::printf("tracking reference vs scenario truth over %zu reorientations: worst %.3f deg\n",
              sc.phasesOfKind(PhaseKind::kReorientHold).size(), worst);
  EXPECT_LT(worst, 0.3);
  // At t0 the angles are the plan's.
  const auto at0 = ref.angles(ref.qCAt0()).value();
  EXPECT_NEAR(at0.radiographic.inclinationDeg, sc.spec().plan.nativeRadiographic.inclinationDeg, 1e-9);
  EXPECT_NEAR(at0.radiographic.anteversionDeg, sc.spec().plan.nativeRadiographic.anteversionDeg, 1e-9);
}

TEST(TrackingReference, MurrayCheckValuesForBothSides) {
  for (Side side : {Side::kLeft, Side::kRight}) {
    const Quat q = expQuat(Vec3(0.3, 0.1, -0.2));
    auto ref = TrackingReference::create(Quat::Identity(), q, Quat::Identity(), q, {side, {40.0, 15.0}});
    ASSERT_TRUE(ref.ok());
    const auto a = ref->angles(q).value();
    EXPECT_NEAR(a.operative.inclinationDeg, 38.38, 0.01);
    EXPECT_NEAR(a.operative.anteversionDeg, 19.28, 0.01);
    EXPECT_NEAR(a.anatomic.inclinationDeg, 42.27, 0.01);
    EXPECT_NEAR(a.anatomic.anteversionDeg, 22.63, 0.01);
  }
}

TEST(TrackingReference, RoundTripsThroughItsRecordAndRejectsCorruptOnes) {
  const Scenario sc = Scenario::builtIn();
  const TrackingReference ref = referenceFromScenario(sc);
  v1::TrackingReferenceRecord rec;
  ref.toRecord(&rec);
  auto back = TrackingReference::fromRecord(rec);
  ASSERT_TRUE(back.ok()) << back.error().describe();
  const Quat q = sc.truth(sc.findPhase("reorient-5")->mid()).cameraMarker.q;
  EXPECT_NEAR(back->angles(q)->radiographic.inclinationDeg, ref.angles(q)->radiographic.inclinationDeg, 1e-6);
  EXPECT_EQ(back->plan().side, ref.plan().side);

  v1::TrackingReferenceRecord bad = rec;
  // Tilt R_A_P by a few degrees and keep it a unit quaternion: the record
  // no longer agrees with itself (R_C_P != R_C_A(t0) R_A_P).
  v1::Quaternion tilted = rec.q_a_p();
  tilted.set_x(tilted.x() + 0.05);
  tilted.set_w(std::sqrt(std::max(0.0, 1.0 - tilted.x() * tilted.x() - tilted.y() * tilted.y() - tilted.z() * tilted.z())));
  *bad.mutable_q_a_p() = tilted;
  EXPECT_EQ(TrackingReference::fromRecord(bad).error().code, ErrorCode::kCorrupt);
  bad = rec;
  bad.set_format(9);
  EXPECT_EQ(TrackingReference::fromRecord(bad).error().code, ErrorCode::kCorrupt);
  bad = rec;
  bad.set_side(v1::HIP_SIDE_UNSPECIFIED);
  EXPECT_FALSE(TrackingReference::fromRecord(bad).ok());
  EXPECT_EQ(TrackingReference::create(Quat(0.1, 0, 0, 0), Quat::Identity(), Quat::Identity(), Quat::Identity(), {})
                .error()
                .code,
            ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace paonav::host
