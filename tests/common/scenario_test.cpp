#include <gtest/gtest.h>

#include "paonav/common/scenario.h"

namespace paonav {
namespace {

TEST(Scenario, BuiltInCoversTheWholeWorkflowInAboutTwoMinutes) {
  const Scenario sc = Scenario::builtIn();
  EXPECT_GT(nsToSec(sc.duration()), 100.0);
  EXPECT_LT(nsToSec(sc.duration()), 150.0);
  EXPECT_EQ(sc.phasesOfKind(PhaseKind::kCalibrationHold).size(), 12u);
  EXPECT_EQ(sc.phasesOfKind(PhaseKind::kReorientHold).size(), 20u);
  ASSERT_NE(sc.findPhase("registration"), nullptr);
  ASSERT_NE(sc.findPhase("attach"), nullptr);
  // Phases tile the timeline without gaps.
  for (size_t i = 1; i < sc.phases().size(); ++i) EXPECT_EQ(sc.phases()[i].start, sc.phases()[i - 1].end);
}

TEST(Scenario, SameSeedSameNoiseWhateverTheOrder) {
  const Scenario a = Scenario::builtIn();
  const Scenario b = Scenario::builtIn();
  const TimeNs t1 = secToNs(50.123), t2 = secToNs(80.5);
  const ImuReading b2 = b.imuReading(t2);
  const ImuReading a1 = a.imuReading(t1);
  const ImuReading a2 = a.imuReading(t2);
  const ImuReading b1 = b.imuReading(t1);
  EXPECT_EQ(a1.qRI.coeffs(), b1.qRI.coeffs());
  EXPECT_EQ(a2.qRI.coeffs(), b2.qRI.coeffs());
  EXPECT_EQ(a1.index, 5012);
}

TEST(Scenario, DifferentSeedsDifferentNoise) {
  ScenarioSpec s = Scenario::builtIn().spec();
  s.seed = 99;
  auto other = Scenario::fromSpec(s);
  ASSERT_TRUE(other.ok());
  const TimeNs t = secToNs(60.0);
  EXPECT_NE(Scenario::builtIn().imuReading(t).qRI.coeffs(), other->imuReading(t).qRI.coeffs());
}

TEST(Scenario, ImuTruthIsConsistentWithTheMarkerPoseAndMounting) {
  const Scenario sc = Scenario::builtIn();
  const ScenarioSpec& s = sc.spec();
  for (double ts : {1.0, 20.0, 45.0, 70.0}) {
    const GroundTruth g = sc.truth(secToNs(ts));
    // R_C_A R_A_I = R_C_P R_P_W R_W_I: camera and IMU agree through the chain.
    const Quat lhs = g.cameraMarker.q * s.qAI;
    const Quat rhs = s.camInPelvis.q.conjugate() * s.qWP.conjugate() * g.qWI;
    EXPECT_LT(angleBetween(lhs, rhs), 1e-9);
    EXPECT_NEAR(g.gravityI.norm(), 9.80665, 1e-9);
  }
}

TEST(Scenario, ImuNoiseAndDriftHaveTheConfiguredSize) {
  const Scenario sc = Scenario::builtIn();
  const ImuModel& m = sc.spec().imu;
  // Hold during the first reorientation: truth fixed, measured scatter ~ noise.
  const Phase* hold = sc.findPhase("reorient-1");
  ASSERT_NE(hold, nullptr);
  double sum2 = 0;
  int n = 0;
  for (TimeNs t = hold->start + secToNs(0.1); t < hold->end; t += msToNs(10)) {
    const ImuReading r = sc.imuReading(t);
    const GroundTruth g = sc.truth(r.t - msToNs(m.latencyMs));
    const double e = angleBetween(r.qRI, g.qRI);
    sum2 += e * e;
    ++n;
  }
  const double rmsDeg = rad2deg(std::sqrt(sum2 / n));
  // Noise (3 axes) plus the tilt bias, at most the configured tilt: the
  // accelerometer offset tilts by its part across gravity.
  const double expected = std::hypot(m.orientationNoiseDeg * std::sqrt(3.0), m.tiltBiasDeg);
  EXPECT_LT(rmsDeg, 1.3 * expected);
  EXPECT_GT(rmsDeg, 0.7 * m.orientationNoiseDeg * std::sqrt(3.0));
  // Yaw drift: R_R_W turns about gravity at the configured rate.
  const GroundTruth g0 = sc.truth(0), g1 = sc.truth(secToNs(60.0));
  EXPECT_NEAR(rad2deg(angleBetween(g0.qRW, g1.qRW)), std::abs(m.yawDriftDegPerMin), 1e-6);
}

TEST(Scenario, MarkerStaysTrackableDuringReorientations) {
  const Scenario sc = Scenario::builtIn();
  const auto& cam = sc.spec().camera.intrinsics;
  for (const Phase* p : sc.phasesOfKind(PhaseKind::kReorientHold)) {
    const GroundTruth g = sc.truth(p->mid());
    for (const Vec3& c : markerCorners(sc.spec().marker.sizeM)) {
      auto px = cam.project(g.cameraMarker.apply(c));
      ASSERT_TRUE(px.has_value()) << p->name;
      EXPECT_TRUE(cam.inImage(*px)) << p->name;
    }
  }
}

TEST(Scenario, AcetabularTruthStartsAtThePlanAndMovesWithTheFragment) {
  const Scenario sc = Scenario::builtIn();
  const auto o = sc.acetabularOrientation(sc.trackingStart());
  EXPECT_NEAR(o.radiographic.inclinationDeg, sc.spec().plan.nativeRadiographic.inclinationDeg, 1e-9);
  EXPECT_NEAR(o.radiographic.anteversionDeg, sc.spec().plan.nativeRadiographic.anteversionDeg, 1e-9);
  const Phase* h = sc.findPhase("reorient-3");
  const auto o3 = sc.acetabularOrientation(h->mid());
  const double moved = std::hypot(o3.radiographic.inclinationDeg - o.radiographic.inclinationDeg,
                                  o3.radiographic.anteversionDeg - o.radiographic.anteversionDeg);
  EXPECT_GT(moved, 1.0);
}

TEST(Scenario, RegistrationAlignsMarkerWithTheAppAndIsHidden) {
  const Scenario sc = Scenario::builtIn();
  const GroundTruth g = sc.truth(sc.findPhase("registration")->mid());
  EXPECT_LT(angleBetween(g.pelvisMarker.q, Quat::Identity()), 1e-9);
  EXPECT_EQ(g.occludedFraction, 1.0);
}

TEST(Scenario, FileOverridesAndPhaseReferencedEvents) {
  auto doc = parseToml(R"(
name = "short"
seed = 5
[motion]
calibration_poses = 4
reorientations = 3
[imu]
yaw_drift_deg_per_min = 1.0
[[occlusion]]
phase = "reorient-2"
fraction = 1.0
[[fault]]
kind = "imu_self_reset"
phase = "reorient-1"
offset_s = 0.5
)", "short.toml");
  ASSERT_TRUE(doc.ok());
  auto sc = Scenario::fromToml(*doc);
  ASSERT_TRUE(sc.ok()) << sc.error().describe();
  EXPECT_EQ(sc->phasesOfKind(PhaseKind::kReorientHold).size(), 3u);
  EXPECT_EQ(sc->spec().imu.yawDriftDegPerMin, 1.0);
  const Phase* r2 = sc->findPhase("reorient-2");
  EXPECT_EQ(sc->occludedFraction(r2->mid()), 1.0);
  EXPECT_EQ(sc->occludedFraction(sc->findPhase("reorient-3")->mid()), 0.0);
  ASSERT_EQ(sc->spec().faults.size(), 1u);
  EXPECT_EQ(sc->spec().faults[0].at, sc->findPhase("reorient-1")->start + secToNs(0.5));
}

TEST(Scenario, BadFileNamesKeyAndReason) {
  auto doc = parseToml("[[fault]]\nkind = \"meltdown\"\nat_s = 3\n", "bad.toml");
  auto sc = Scenario::fromToml(*doc);
  ASSERT_FALSE(sc.ok());
  EXPECT_NE(sc.error().message.find("fault[0].kind"), std::string::npos) << sc.error().message;
  auto doc2 = parseToml("[[occlusion]]\nphase = \"nope\"\n", "bad2.toml");
  auto sc2 = Scenario::fromToml(*doc2);
  ASSERT_FALSE(sc2.ok());
  EXPECT_NE(sc2.error().message.find("occlusion[0].phase"), std::string::npos) << sc2.error().message;
  auto doc3 = parseToml("[imu]\nrate = 5\n", "bad3.toml");
  auto sc3 = Scenario::fromToml(*doc3);
  ASSERT_FALSE(sc3.ok());
  EXPECT_NE(sc3.error().message.find("imu.rate"), std::string::npos) << sc3.error().message;
}

}  // namespace
}  // namespace paonav

namespace paonav {
namespace {
TEST(Scenario, AnImuDriftTurnsTheImuAwayFromTheTruthAndKeepsTheAngle) {
  auto clean = Scenario::fromToml(*parseToml("seed = 4\n", "clean.toml"));
  auto doc = parseToml(
      "seed = 4\n[[fault]]\nkind = \"imu_drift\"\nat_s = 20\nduration_s = 2\nrate_deg_s = 7.5\naxis_r = [0, 0, 2]\n",
      "drift.toml");
  auto drift = Scenario::fromToml(*doc);
  ASSERT_TRUE(clean.ok() && drift.ok()) << (drift.ok() ? clean.error().describe() : drift.error().describe());
  auto angleApart = [&](double s) {
    const TimeNs t = secToNs(s);
    return rad2deg(angleBetween(drift->imuReading(t).qRI, clean->imuReading(t).qRI));
  };
  EXPECT_NEAR(angleApart(19.9), 0.0, 1e-9);
  EXPECT_NEAR(angleApart(21.0), 7.5, 1e-6);
  EXPECT_NEAR(angleApart(23.0), 15.0, 1e-6) << "the angle reached is kept";
  // The gyro reports the turn while it lasts (the lie is consistent), not after.
  const Vec3 extra = drift->imuReading(secToNs(21.0)).angularRateI - clean->imuReading(secToNs(21.0)).angularRateI;
  EXPECT_NEAR(rad2deg(extra.norm()), 7.5, 1e-6);
  const Vec3 after = drift->imuReading(secToNs(23.0)).angularRateI - clean->imuReading(secToNs(23.0)).angularRateI;
  EXPECT_NEAR(after.norm(), 0.0, 1e-12);
  // A drift needs a duration and an axis.
  auto bad = Scenario::fromToml(*parseToml("[[fault]]\nkind = \"imu_drift\"\nat_s = 3\nrate_deg_s = 5\n", "b.toml"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("fault[0].duration_s"), std::string::npos) << bad.error().message;
}

TEST(Scenario, ATimestampGlitchShiftsOnlyTheSamplesInItsWindow) {
  auto sc = Scenario::fromToml(*parseToml(
      "[[fault]]\nkind = \"imu_timestamp_glitch\"\nat_s = 20\nduration_s = 0.005\nahead_s = 10\n"
      "[[fault]]\nkind = \"camera_timestamp_glitch\"\nat_s = 30\nduration_s = 0.02\nahead_s = -2\n",
      "glitch.toml"));
  ASSERT_TRUE(sc.ok()) << sc.error().describe();
  EXPECT_EQ(sc->timestampGlitch(FaultKind::kImuTimestampGlitch, secToNs(20.0)), 10 * kNsPerSec);
  EXPECT_EQ(sc->timestampGlitch(FaultKind::kImuTimestampGlitch, secToNs(20.01)), 0) << "the next IMU sample";
  EXPECT_EQ(sc->timestampGlitch(FaultKind::kImuTimestampGlitch, secToNs(30.0)), 0) << "another kind";
  EXPECT_EQ(sc->timestampGlitch(FaultKind::kCameraTimestampGlitch, secToNs(30.01)), -2 * kNsPerSec);
}

TEST(Scenario, ImuReadingAtItsOwnLatchTimeIsTheSameSample) {
  const Scenario sc = Scenario::builtIn();
  for (TimeNs t : {secToNs(1.0), secToNs(33.33), secToNs(101.27)}) {
    const ImuReading r = sc.imuReading(t);
    EXPECT_LE(r.t, t);
    EXPECT_GT(r.t + msToNs(10), t);
    EXPECT_EQ(sc.imuReading(r.t).index, r.index);
    EXPECT_EQ(sc.imuReading(r.t - 1).index + 1, r.index);
  }
}

TEST(Scenario, ImuSamplesKeepChangingBeforeTheEpoch) {
  const Scenario sc = Scenario::builtIn();
  const ImuReading a = sc.imuReading(-secToNs(1.0));
  const ImuReading b = sc.imuReading(-secToNs(1.0) + msToNs(10));
  EXPECT_EQ(a.index, -100);
  EXPECT_EQ(b.index, -99);
  EXPECT_NE(a.qRI.coeffs(), b.qRI.coeffs());
  EXPECT_LT(rad2deg(angleBetween(a.qRI, sc.truth(0).qRI)), 1.0);
}
}  // namespace
}  // namespace paonav

namespace paonav {
namespace {
TEST(Scenario, CalibrationPosesAreClearlyDistinct) {
  const Scenario sc = Scenario::builtIn();
  const auto holds = sc.phasesOfKind(PhaseKind::kCalibrationHold);
  ASSERT_EQ(holds.size(), 12u);
  for (size_t i = 0; i < holds.size(); ++i)
    for (size_t j = 0; j < i; ++j) {
      const double d = rad2deg(angleBetween(sc.truth(holds[i]->mid()).cameraMarker.q,
                                            sc.truth(holds[j]->mid()).cameraMarker.q));
      EXPECT_GE(d, 15.0) << "poses " << j + 1 << " and " << i + 1;
    }
}
}  // namespace
}  // namespace paonav

#include "paonav/common/aruco_dictionary.h"

namespace paonav {
namespace {
TEST(ArucoDictionary, NamesMapToOpenCvValuesAndUnknownNamesAreRefused) {
  EXPECT_EQ(arucoDictionaryId("DICT_4X4_50").value(), 0);
  EXPECT_EQ(arucoDictionaryId("DICT_6X6_250").value(), 10);
  EXPECT_EQ(arucoDictionaryId("DICT_APRILTAG_36h11").value(), 20);
  EXPECT_FALSE(arucoDictionaryId("DICT_4X4_51").ok());
  auto doc = parseToml("[marker]\ndictionary = \"DICT_9X9_1\"\n", "d.toml");
  auto sc = Scenario::fromToml(*doc);
  ASSERT_FALSE(sc.ok());
  EXPECT_NE(sc.error().message.find("marker.dictionary"), std::string::npos) << sc.error().message;
}

// A quiet IMU (no noise, drift, latency): only the error under test remains.
ScenarioSpec quietImu() {
  ScenarioSpec s = Scenario::builtIn().spec();
  s.imu.orientationNoiseDeg = 0;
  s.imu.tiltBiasDeg = 0;
  s.imu.yawDriftDegPerMin = 0;
  s.imu.latencyMs = 0;
  return s;
}

// The issue-15 failure: a tilt bias that rotates the reference frame cancels
// in every relative rotation (calibration, registration to t0). Fixed in the
// body frame, it changes the relative rotation between two orientations.
TEST(Scenario, TiltBiasIsFixedInTheBodyAndDoesNotCancel) {
  ScenarioSpec s = quietImu();
  s.imu.tiltBiasDeg = 5.0;
  const Scenario biased = *Scenario::fromSpec(s);
  const Scenario clean = *Scenario::fromSpec(quietImu());
  const Phase* a = clean.findPhase("calibration-1");
  const Phase* b = clean.findPhase("calibration-2");
  ASSERT_TRUE(a && b);
  auto relative = [](const Scenario& sc, TimeNs ta, TimeNs tb) {
    return Quat(sc.imuReading(ta).qRI.conjugate() * sc.imuReading(tb).qRI);
  };
  const double differs = rad2deg(angleBetween(relative(biased, a->mid(), b->mid()), relative(clean, a->mid(), b->mid())));
  EXPECT_GT(differs, 0.5);
  // At each orientation the error is the angle between true and biased "up"
  // in I, no more than the configured tilt.
  for (const Phase* p : {a, b}) {
    const double err = rad2deg(angleBetween(biased.imuReading(p->mid()).qRI, clean.imuReading(p->mid()).qRI));
    EXPECT_LE(err, 5.0 + 1e-9) << p->name;
    EXPECT_GT(err, 0.0) << p->name;
  }
}

// IMUPLUS heading comes from the gyro: a scale error turns it by that fraction
// of the rotation about the vertical, integrated here independently.
TEST(Scenario, GyroScaleErrorTurnsTheHeadingByThatFractionOfTheVerticalRotation) {
  ScenarioSpec s = quietImu();
  s.imu.gyroScaleError = 0.02;
  const Scenario scaled = *Scenario::fromSpec(s);
  const Scenario clean = *Scenario::fromSpec(quietImu());
  const TimeNs end = clean.findPhase("calibration-6")->mid();
  double vertical = 0;
  Quat prev = clean.truth(0).qWI;
  for (TimeNs t = msToNs(1); t <= end; t += msToNs(1)) {
    const Quat q = clean.truth(t).qWI;
    vertical += (prev * logQuat(prev.conjugate() * alignSign(q, prev))).z();
    prev = q;
  }
  ASSERT_GT(std::abs(vertical), deg2rad(10.0));  // the calibration poses turn about the vertical
  const Quat err = scaled.imuReading(end).qRI * clean.imuReading(end).qRI.conjugate();  // in R
  const Vec3 v = logQuat(err);
  EXPECT_NEAR(v.z(), 0.02 * vertical, 0.002 * std::abs(vertical) + 1e-4);
  EXPECT_LT(std::hypot(v.x(), v.y()), 1e-6);  // tilt is held by the accelerometer
}

// IMUPLUS's rate threshold: rotation slower than it is not integrated, so
// the heading lacks the vertical rotation turned slowly (integrated here
// independently, on 1 ms steps), and tilt is untouched.
TEST(Scenario, RateThresholdDropsTheSlowPartOfTheHeading) {
  ScenarioSpec s = quietImu();
  s.imu.slowRotationThresholdDps = 5.0;
  const Scenario thresholded = *Scenario::fromSpec(s);
  const Scenario clean = *Scenario::fromSpec(quietImu());
  const TimeNs end = clean.findPhase("calibration-6")->mid();
  double slow = 0, all = 0;
  Quat prev = clean.truth(0).qWI;
  for (TimeNs t = msToNs(1); t <= end; t += msToNs(1)) {
    const Quat q = clean.truth(t).qWI;
    const Vec3 dW = prev * logQuat(prev.conjugate() * alignSign(q, prev));
    all += dW.z();
    if (rad2deg(dW.norm()) / 1e-3 < 5.0) slow += dW.z();
    prev = q;
  }
  ASSERT_GT(std::abs(slow), deg2rad(0.2));  // minimum-jerk moves start and end slowly
  ASSERT_GT(std::abs(all - slow), std::abs(slow));
  const Quat err = thresholded.imuReading(end).qRI * clean.imuReading(end).qRI.conjugate();  // in R
  const Vec3 v = logQuat(err);
  EXPECT_NEAR(v.z(), -slow, 0.05 * std::abs(slow) + deg2rad(0.01));
  EXPECT_LT(std::hypot(v.x(), v.y()), 1e-6);
  // Off by default: the built-in chip integrates every rotation.
  EXPECT_EQ(Scenario::builtIn().spec().imu.slowRotationThresholdDps, 0.0);
}

TEST(Scenario, WaitBeforeT0KeepsTheMarkerStillAndOutOfView) {
  ScenarioSpec s = Scenario::builtIn().spec();
  s.motion.waitBeforeT0S = 300;
  const Scenario sc = *Scenario::fromSpec(s);
  const Phase* w = sc.findPhase("wait-before-t0");
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->end - w->start, secToNs(300.0));
  EXPECT_EQ(sc.findPhase("registration")->end, w->start);
  EXPECT_EQ(sc.occludedFraction(w->mid()), 1.0);
  EXPECT_LT(sc.truth(w->mid()).angularRateI.norm(), 1e-9);
  EXPECT_NEAR(nsToSec(sc.duration() - Scenario::builtIn().duration()), 300.0, 1e-6);
}

// The camera rides on the pelvis: pelvis motion leaves the camera's view of
// the marker as it was and shows only in the IMU.
TEST(Scenario, PelvisMotionMovesTheImuNotTheCameraView) {
  ScenarioSpec s = quietImu();
  s.motion.pelvisMotionDeg = 1.0;
  const Scenario moving = *Scenario::fromSpec(s);
  const Scenario still = *Scenario::fromSpec(quietImu());
  const TimeNs t = still.findPhase("reorient-3")->mid();
  EXPECT_LT(angleBetween(moving.truth(t).cameraMarker.q, still.truth(t).cameraMarker.q), 1e-12);
  const double turned = rad2deg(angleBetween(moving.pelvisInWorld(t), still.pelvisInWorld(t)));
  EXPECT_GT(turned, 0.3);
  EXPECT_NEAR(rad2deg(angleBetween(moving.truth(t).qWI, still.truth(t).qWI)), turned, 1e-6);
  EXPECT_LT(angleBetween(moving.pelvisInWorld(still.trackingStart()), s.qWP), 1e-12);
}

}  // namespace
}  // namespace paonav
