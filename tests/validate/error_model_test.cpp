// The study's error model (issue 15, after the adversarial review): each
// error a real setup has is drawn where it belongs — per chip, per case, at
// both ends of the reference's Delta R — and the paper modes run the printed
// filter. No rendering: these check the model itself, fast.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "paonav/validate/imu_source.h"
#include "paonav/validate/runner.h"
#include "paonav/validate/study.h"

namespace paonav::validate {
namespace {

Study parse(const std::string& toml) {
  auto doc = parseToml(toml, "model.toml");
  EXPECT_TRUE(doc.ok());
  auto s = parseStudy(*doc);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().describe());
  return s.ok() ? *s : Study{};
}

constexpr const char* kCases = R"(
[[case]]
seed = 101
[[case]]
seed = 102
[[case]]
seed = 201
[[case]]
seed = 202
[[case]]
seed = 301
[[case]]
seed = 302
)";

// Heading of q's x axis about the vertical, degrees.
double headingDeg(const Quat& q) {
  const Vec3 x = q * Vec3::UnitX();
  return rad2deg(std::atan2(x.y(), x.x()));
}

// Two BNO055s drift independently: the pelvis IMU's heading drift, tilt and
// scale error are its own draws, not the marker IMU's.
TEST(ErrorModel, PelvisImuHasItsOwnChipErrors) {
  const Study s = parse(std::string("[noise]\nyaw_drift_deg_per_min = 1.0\nimu_tilt_bias_deg = 0.5\n"
                                    "gyro_scale_error = 0.01\nimu_latency_ms = 10\nimu_orientation_noise_deg = 0\n") +
                        kCases);
  int sameSign = 0;
  for (const StudyCase& c : s.cases) {
    auto sc = scenarioForCase(s, c);
    ASSERT_TRUE(sc.ok()) << sc.error().describe();
    const CaseErrors e = drawCaseErrors(s, c, sc->spec().camera.intrinsics);
    const double marker = sc->spec().imu.yawDriftDegPerMin;
    const double pelvis = e.pelvisImu.yawDriftDegPerMin;
    EXPECT_NE(marker, pelvis) << c.name;
    sameSign += (marker > 0) == (pelvis > 0);
    EXPECT_NE(e.pelvisImu.gyroScaleError, sc->spec().imu.gyroScaleError) << c.name;
    EXPECT_NEAR(rad2deg(std::atan(e.pelvisImu.accelOffsetC.norm() / 9.80665)), 0.5, 1e-9);
    EXPECT_EQ(e.pelvisImu.latencyMs, 10.0);

    // Still pelvis: over a minute its reading turns by its own drift only,
    // and it is tilted off the camera by its accelerometer offset.
    const PelvisImu imu(*sc, e.pelvisImu);
    const Quat a = imu.reading(secToNs(10.0), 0), b = imu.reading(secToNs(70.0), 1);
    double turned = headingDeg(b) - headingDeg(a);
    turned = std::remainder(turned, 360.0);
    EXPECT_NEAR(turned, -pelvis, 0.05) << c.name;  // R_R'_W turns by -drift
    const Quat qWC = (sc->pelvisInWorld(secToNs(10.0)) * sc->spec().camInPelvis.q).normalized();
    const Vec3 upReported = a.conjugate() * Vec3::UnitZ();
    const Vec3 upTrue = qWC.conjugate() * Vec3::UnitZ();
    // At most the offset's full size (its component along "up" tilts nothing).
    const double tiltDeg = rad2deg(std::acos(std::clamp(upReported.dot(upTrue), -1.0, 1.0)));
    EXPECT_GT(tiltDeg, 0.01) << c.name;
    EXPECT_LE(tiltDeg, 0.5 + 1e-6) << c.name;
  }
  EXPECT_LT(sameSign, static_cast<int>(s.cases.size())) << "independent signs: some case must differ";
}

// The heading drift rate is a per-case draw (sign and size) of the study's
// 1 sigma, not one constant.
TEST(ErrorModel, HeadingDriftIsDrawnPerCaseWithBothSigns) {
  const Study s = parse(std::string("[noise]\nyaw_drift_deg_per_min = 1.0\n") + kCases);
  int positive = 0, negative = 0;
  for (const StudyCase& c : s.cases) {
    const double rate = scenarioForCase(s, c)->spec().imu.yawDriftDegPerMin;
    EXPECT_LT(std::abs(rate), 5.0) << c.name;
    positive += rate > 0;
    negative += rate < 0;
  }
  EXPECT_GT(positive, 0);
  EXPECT_GT(negative, 0);
  const Study quiet = parse(std::string("[noise]\nyaw_drift_deg_per_min = 0\n") + kCases);
  for (const StudyCase& c : quiet.cases) EXPECT_EQ(scenarioForCase(quiet, c)->spec().imu.yawDriftDegPerMin, 0.0);
}

// The study's paper modes are the printed filter: every detected marker is
// an update (no gate) and nothing re-initialises it, whatever the options
// after the name; the other modes keep the host's gate and re-initialisation.
// (AccuracyAdversary.PaperFilterKeepsItsFirstAlignment runs such a filter
// through 30 disagreeing frames.)
TEST(ErrorModel, PaperModesHaveNoGateAndNoReinit) {
  for (const char* mode : {"paper", "paper:frame", "paper:frame,q=0.001,r=0.8", "paper:pelvis-imu"}) {
    const host::FusionOptions o = fusionOptionsForMode(*parseModeSpec(mode));
    EXPECT_EQ(o.kind, host::FusionKind::kPaper) << mode;
    EXPECT_TRUE(std::isinf(o.gateChi2)) << mode;
    EXPECT_EQ(o.reinitAfterRejections, std::numeric_limits<int>::max()) << mode;
    EXPECT_EQ(o.initAgreeingFixes, 1) << mode;  // as printed: from its first fix
  }
  EXPECT_DOUBLE_EQ(fusionOptionsForMode(*parseModeSpec("paper:q=0.001,r=0.8")).paperProcessNoisePerS, 0.001);
  EXPECT_DOUBLE_EQ(fusionOptionsForMode(*parseModeSpec("paper:q=0.001,r=0.8")).markerSigmaDeg, 0.8);
  const host::FusionOptions defaults;
  for (const char* mode : {"mekf", "marker-only", "imu-only"}) {
    const host::FusionOptions o = fusionOptionsForMode(*parseModeSpec(mode));
    EXPECT_EQ(o.gateChi2, defaults.gateChi2) << mode;
    EXPECT_EQ(o.reinitAfterRejections, defaults.reinitAfterRejections) << mode;
    EXPECT_EQ(o.initAgreeingFixes, defaults.initAgreeingFixes) << mode;
  }
}

// The reference measures both ends of its Delta R: at tm = t0 its angles are
// off by the t0 capture's error (plus the measurement's), the same in every
// measurement of the case.
TEST(ErrorModel, ReferenceHasItsErrorAtT0Too) {
  const Study s = parse(std::string("[noise]\nreference_noise_deg = 0.2\n") + kCases);
  auto sc = scenarioForCase(s, s.cases[0]);
  ASSERT_TRUE(sc.ok());
  CaseErrors e = drawCaseErrors(s, s.cases[0], sc->spec().camera.intrinsics);
  const double t0Deg = rad2deg(angleOf(e.qReferenceBodyAtT0));
  EXPECT_GT(t0Deg, 0.0);
  EXPECT_LT(t0Deg, 1.0);
  const TimeNs t0 = sc->trackingStart();
  const AnglePair native = sc->spec().plan.nativeRadiographic;
  // The mean over many measurements at t0 is the t0 error, not zero.
  double meanInc = 0, meanAnt = 0;
  const int n = 400;
  for (int k = 1; k <= n; ++k) {
    const AnglePair r = referenceAngles(*sc, e, 0.2, t0, t0, s.cases[0].seed, static_cast<uint64_t>(k));
    meanInc += (r.inclinationDeg - native.inclinationDeg) / n;
    meanAnt += (r.anteversionDeg - native.anteversionDeg) / n;
  }
  CaseErrors withoutT0 = e;
  withoutT0.qReferenceBodyAtT0 = Quat::Identity();
  const AnglePair atT0 = referenceAngles(*sc, withoutT0, 0.0, t0, t0, 1, 1);
  EXPECT_NEAR(atT0.inclinationDeg, native.inclinationDeg, 1e-9);
  const AnglePair onlyT0 = referenceAngles(*sc, e, 0.0, t0, t0, 1, 1);
  EXPECT_NEAR(meanInc, onlyT0.inclinationDeg - native.inclinationDeg, 0.05);
  EXPECT_NEAR(meanAnt, onlyT0.anteversionDeg - native.anteversionDeg, 0.05);
  EXPECT_GT(std::hypot(onlyT0.inclinationDeg - native.inclinationDeg, onlyT0.anteversionDeg - native.anteversionDeg),
            0.02);
}

// The host's native angles come from its own plan, a per-case rotation of
// the true axis of the configured size; the reference keeps the truth.
TEST(ErrorModel, HostNativeAxisHasItsOwnPerCaseError) {
  const Study s = parse(std::string("[noise]\nnative_axis_error_deg = 1.0\n") + kCases);
  double largest = 0;
  for (const StudyCase& c : s.cases) {
    const CaseErrors e = drawCaseErrors(s, c, CameraIntrinsics{});
    const double d = std::hypot(e.hostNative.inclinationDeg - c.native.inclinationDeg,
                                e.hostNative.anteversionDeg - c.native.anteversionDeg);
    EXPECT_LT(d, 6.0) << c.name;
    largest = std::max(largest, d);
  }
  EXPECT_GT(largest, 0.3);
  const Study quiet = parse(kCases);
  const CaseErrors q = drawCaseErrors(quiet, quiet.cases[0], CameraIntrinsics{});
  EXPECT_EQ(q.hostNative.inclinationDeg, quiet.cases[0].native.inclinationDeg);
  EXPECT_EQ(q.hostNative.anteversionDeg, quiet.cases[0].native.anteversionDeg);
}

// occlusion_run: the hidden share comes in contiguous stretches, each one
// occlusion over several reorientations, with visible ones between them.
TEST(ErrorModel, LongOcclusionsHideContiguousStretches) {
  const Study s = parse(std::string("reorientations = 20\n[noise]\nocclusion_fraction = 0.3\nocclusion_run = 3\n") +
                        kCases);
  for (const StudyCase& c : s.cases) {
    auto sc = scenarioForCase(s, c);
    ASSERT_TRUE(sc.ok()) << sc.error().describe();
    ASSERT_EQ(sc->spec().occlusions.size(), 2u) << c.name;
    std::vector<int> hidden;
    for (const Phase* p : sc->phasesOfKind(PhaseKind::kReorientHold))
      if (sc->occludedFraction(p->mid()) == 1.0) hidden.push_back(p->index);
    ASSERT_EQ(hidden.size(), 6u) << c.name;
    for (const Occlusion& o : sc->spec().occlusions) {
      // Each stretch covers three moves and holds without a visible instant.
      const Phase* first = sc->phaseAt(o.start);
      ASSERT_EQ(first->kind, PhaseKind::kReorientMove);
      const Phase* last = sc->phaseAt(o.end - 1);
      ASSERT_EQ(last->kind, PhaseKind::kReorientHold);
      EXPECT_EQ(last->index - first->index, 2) << c.name;
    }
    const Occlusion& a = sc->spec().occlusions[0];
    const Occlusion& b = sc->spec().occlusions[1];
    EXPECT_GT(b.start, a.end) << c.name << ": stretches must be separated by a visible reorientation";
  }
  const Study crowded = parse(std::string("reorientations = 20\n[noise]\nocclusion_fraction = 0.9\nocclusion_run = 2\n") +
                              kCases);
  auto bad = scenarioForCase(crowded, crowded.cases[0]);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("occlusion_run"), std::string::npos) << bad.error().message;
}

// The shipped studies parse and every case of them builds (their occlusion
// stretches fit), and the realistic one uses the long occlusions and the
// native-axis error.
TEST(ErrorModel, ShippedStudiesBuildEveryCase) {
  for (const char* name : {"paper.toml", "occlusion.toml", "realistic.toml", "paper-setup.toml"}) {
    auto s = loadStudy(std::string(PAONAV_SOURCE_DIR) + "/tools/validate/studies/" + name);
    ASSERT_TRUE(s.ok()) << name << ": " << s.error().describe();
    for (const StudyCase& c : s->cases) EXPECT_TRUE(scenarioForCase(*s, c).ok()) << name << " " << c.name;
    if (std::string(name) == "realistic.toml") {
      EXPECT_GT(s->noise.occlusionRun, 1);
      EXPECT_GT(s->noise.nativeAxisErrorDeg, 0.0);
    }
  }
}

}  // namespace
}  // namespace paonav::validate
