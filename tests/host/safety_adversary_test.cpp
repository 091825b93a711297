// Adversarial review of the merged fusion for patient safety (issue 15,
// part 4): the mekf, its consistency tests, the slow drift check and the
// planar pose's ambiguity test, attacked with inputs the filter's own model
// does not generate. The probes that expose a defect not fixed here are in
// tests/host/probes/ (not built); the faults and their numbers are in
// deploy/SECURITY.md ("Known faults of the fusion itself").

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "support/safety_rig.h"

namespace paonav::host::safety {
namespace {

// ---------------------------------------------------------------------------
// 1. Can the Monte Carlo NEES/NIS test of fusion_consistency_test.cpp fail?
// The same truth (its model at the default options), the same criteria, a
// filter whose noise is mis-set.

struct McResult {
  double anees = 0.0, anis = 0.0, neesFrac = 0.0, nisFrac = 0.0, rmsMekfDeg = 0.0, rmsMarkerDeg = 0.0;
  bool passes() const {
    return neesFrac >= 0.85 && nisFrac >= 0.85 && std::abs(anees - 3.0) <= 0.6 && std::abs(anis - 3.0) <= 0.6 &&
           rmsMekfDeg <= rmsMarkerDeg;
  }
};

McResult monteCarlo(const FusionOptions& truthModel, const FusionOptions& filterOptions, double markerCovScale,
                    int runs) {
  constexpr double kImuHz = 100.0, kDurationS = 12.0;
  const CameraIntrinsics k;
  const double size = 0.035, cornerSigma = 0.25;
  struct Step {
    double nees = 0.0, nis = 0.0, e2 = 0.0, m2 = 0.0;
    int nisRuns = 0;
  };
  std::vector<Step> steps;
  for (int run = 0; run < runs; ++run) {
    std::mt19937_64 rng(5000 + static_cast<uint64_t>(run));
    std::normal_distribution<double> n01(0.0, 1.0);
    const auto g3 = [&](double s) -> Vec3 { return Vec3(n01(rng), n01(rng), n01(rng)) * s; };
    const Pose base = testing::facingPose(0.16, 25.0, 40.0, 0.01, -0.005, 20.0);
    const Vec3 axis = Vec3(0.3, 1.0, 0.2).normalized();
    const Quat qAI = expQuat(Vec3(0.4, -0.3, 1.2));
    const FusionOptions& o = truthModel;
    Quat qCR = expQuat(g3(1.0));
    Vec3 b = g3(deg2rad(o.imuAbsoluteSigmaDeg));
    // The NEES from the first frame on: the filter starts from it.
    FusionOptions fo = filterOptions;
    fo.initAgreeingFixes = 1;
    FusionOptions mo = fo;
    mo.kind = FusionKind::kMarkerOnly;
    auto mekf = makeOrientationFilter(fo), marker = makeOrientationFilter(mo);
    EXPECT_TRUE(mekf->setCalibration(qAI).ok());
    EXPECT_TRUE(marker->setCalibration(qAI).ok());
    const double dt = 1.0 / kImuHz, phi = std::exp(-dt / o.imuErrorCorrelationS);
    const double sB = deg2rad(o.imuAbsoluteSigmaDeg), sAl = deg2rad(o.alignmentRandomWalkDegPerSqrtS);
    const double kRot = deg2rad(o.imuErrorPerRotationDegPerSqrtDeg), sW = deg2rad(o.imuWhiteSigmaDeg);
    Quat prev = base.q;
    size_t frame = 0;
    for (int i = 0; i < static_cast<int>(kDurationS * kImuHz); ++i) {
      const double s = i * dt;
      const TimeNs t = static_cast<TimeNs>(std::llround(s * 1e9));
      const Quat qCA = (expQuat(axis * deg2rad(10.0 * std::sin(1.3 * s))) * base.q).normalized();
      const double rotDeg = rad2deg(angleBetween(prev, qCA));
      prev = qCA;
      if (i > 0) {
        qCR = (expQuat(g3(sAl * std::sqrt(dt))) * qCR).normalized();
        b = phi * b + g3(std::sqrt(sB * sB * (1.0 - phi * phi) + kRot * kRot * rotDeg));
      }
      const Quat qRI = (expQuat(g3(sW)) * qCR.conjugate() * expQuat(-b) * qCA * qAI).normalized();
      EXPECT_TRUE(mekf->propagate(t, qRI).ok());
      EXPECT_TRUE(marker->propagate(t, std::nullopt).ok());
      if (i % 3 != 0) continue;
      auto c = *projectCorners(k, Pose{qCA, base.t}, size);
      for (auto& p : c) p += g3(cornerSigma).head<2>();
      PlanarPoseOptions po;
      po.cornerSigmaPx = cornerSigma;
      auto pose = estimatePlanarPose(c, size, k, qCA, po);
      if (!pose.ok()) continue;
      const MarkerObservation z{t, pose->best().cameraMarker.q, 0.5, markerCovScale * pose->best().rotationCovariance};
      auto u = mekf->update(z);
      (void)marker->update(z);
      const FilterEstimate e = mekf->estimate(), m = marker->estimate();
      if (steps.size() <= frame) steps.resize(frame + 1);
      Step& st = steps[frame++];
      const Vec3 err = logQuat(qCA * e.qCA.conjugate());
      st.nees += err.dot(e.covariance.ldlt().solve(err));
      if (u.ok() && u->accepted && !u->initialised) {
        st.nis += u->nis;
        ++st.nisRuns;
      }
      st.e2 += err.squaredNorm();
      st.m2 += logQuat(qCA * m.qCA.conjugate()).squaredNorm();
    }
  }
  McResult r;
  const double lo = chiSquareQuantile(3 * runs, 0.025), hi = chiSquareQuantile(3 * runs, 0.975);
  int in = 0, n = 0, nisIn = 0, nisSteps = 0, nisCount = 0;
  double nees = 0.0, nis = 0.0, e2 = 0.0, m2 = 0.0;
  for (size_t i = 3; i < steps.size(); ++i) {
    const Step& st = steps[i];
    ++n;
    in += st.nees >= lo && st.nees <= hi;
    nees += st.nees;
    if (st.nisRuns >= runs / 2) {
      const double l = chiSquareQuantile(3 * st.nisRuns, 0.025), h = chiSquareQuantile(3 * st.nisRuns, 0.975);
      ++nisSteps;
      nisIn += st.nis >= l && st.nis <= h;
      nis += st.nis;
      nisCount += st.nisRuns;
    }
    e2 += st.e2;
    m2 += st.m2;
  }
  r.anees = nees / (n * runs);
  r.anis = nis / std::max(nisCount, 1);
  r.neesFrac = static_cast<double>(in) / n;
  r.nisFrac = nisSteps > 0 ? static_cast<double>(nisIn) / nisSteps : 0.0;
  r.rmsMekfDeg = rad2deg(std::sqrt(e2 / (n * runs)));
  r.rmsMarkerDeg = rad2deg(std::sqrt(m2 / (n * runs)));
  return r;
}

void printMc(const char* what, const McResult& r) {
  std::printf("%-34s ANEES %6.2f (%3.0f %% in), ANIS %6.2f (%3.0f %% in), RMS mekf %.3f marker-only %.3f deg: %s\n",
              what, r.anees, 100.0 * r.neesFrac, r.anis, 100.0 * r.nisFrac, r.rmsMekfDeg, r.rmsMarkerDeg,
              r.passes() ? "passes" : "fails");
}

TEST(SafetyConsistencyTest, TheMonteCarloCriteriaPassTheNominalFilterAndRejectAMisSetMarkerOrImuNoise) {
  const FusionOptions nominal;
  constexpr int kRuns = 12;
  const McResult ok = monteCarlo(nominal, nominal, 1.0, kRuns);
  printMc("nominal", ok);
  EXPECT_TRUE(ok.passes());

  const McResult r01 = monteCarlo(nominal, nominal, 0.1, kRuns);
  printMc("marker covariance x0.1", r01);
  EXPECT_FALSE(r01.passes());
  const McResult r10 = monteCarlo(nominal, nominal, 10.0, kRuns);
  printMc("marker covariance x10", r10);
  EXPECT_FALSE(r10.passes());

  FusionOptions noB = nominal;
  noB.imuAbsoluteSigmaDeg = 0.0;
  noB.imuErrorPerRotationDegPerSqrtDeg = 0.0;
  const McResult rB = monteCarlo(nominal, noB, 1.0, kRuns);
  printMc("IMU error b off (sigma 0, k_rot 0)", rB);
  EXPECT_FALSE(rB.passes());

  FusionOptions noWalk = nominal;
  noWalk.alignmentRandomWalkDegPerSqrtS = 0.0;
  const McResult rW = monteCarlo(nominal, noWalk, 1.0, kRuns);
  printMc("alignment random walk x0", rW);  // at the edge of the criteria: printed, not asserted

  FusionOptions noWhite = nominal;
  noWhite.imuWhiteSigmaDeg = 0.0;
  const McResult rN = monteCarlo(nominal, noWhite, 1.0, kRuns);
  printMc("IMU white noise x0", rN);
  EXPECT_FALSE(rN.passes());
}

// ---------------------------------------------------------------------------
// 2. The same filter on the project's simulator (common/scenario): the IMU
// as the scenario makes it (latency, tilt bias fixed in the body, heading
// drift, gyro scale), not as the filter models it; the marker as often
// hidden as seen. The scenario's pelvis motion is left out here: it makes
// the drift check flag a consistent run (probes/safety_probes.cpp.txt).

TEST(SafetyScenarioTest, OnTheSimulatorsImuTheMekfIsConsistentUnflaggedAndNeverWorseThanTheMarkerAlone) {
  for (const bool realistic : {false, true}) {
    std::vector<std::vector<Sample>> runs;
    for (uint64_t seed : {11u, 12u, 13u, 14u}) {
      ScenarioProbe p;
      p.spec = realistic ? realisticSpec(seed) : Scenario::builtIn().spec();
      p.spec.seed = seed;
      p.spec.motion.pelvisMotionDeg = 0.0;
      addOcclusions(&p.spec, 12.0, 3.0);
      p.noiseSeed = seed;
      runs.push_back(runScenario(p));
    }
    const Summary s = summarise(runs, secToNs(1.0));
    printSummary(realistic ? "scenario, realistic IMU" : "scenario, default IMU", s);
    ASSERT_GT(s.frames, 5000);
    // Not over-confident on errors its model does not make: the average
    // NEES at most 20 % over its 3 dof, and the 99 % tail no fuller than 2 %.
    EXPECT_LT(s.anees, 3.6);
    EXPECT_LT(s.neesOver99, 0.02);
    EXPECT_LE(s.rmsSeenMekf, s.rmsSeenMarker) << "never worse than the marker alone while it is seen";
    EXPECT_LE(s.rmsHoldMekf, s.rmsHoldMarker) << "... nor on a still marker";
    EXPECT_EQ(s.flaggedFrac, 0.0) << "a consistent run is never shown as a disagreement";
    EXPECT_LT(s.maxLiveErrDeg, 1.0);
  }
}

// ---------------------------------------------------------------------------
// 3. The slow drift check and the NIS window against faults the scenario
// can make: a steady heading drift, a step of the IMU's reference during an
// occlusion, a marker re-glued at a wrong angle after t0.

TEST(SafetyDriftTest, AThreeDegPerMinuteHeadingDriftRaisesNoAlarmAndStaysBelowTwoDegreesWhileLive) {
  std::vector<std::vector<Sample>> drifting;
  for (uint64_t seed : {21u, 22u, 23u}) {
    ScenarioProbe p;
    p.spec.seed = seed;
    p.spec.imu.yawDriftDegPerMin = 3.0;
    addOcclusions(&p.spec, 30.0, 15.0);  // IMU only for 15 s at a time
    p.noiseSeed = seed;
    drifting.push_back(runScenario(p));
  }
  const Summary d = summarise(drifting, secToNs(1.0));
  printSummary("3 deg/min heading drift, 15 s occlusions", d);
  EXPECT_EQ(d.flaggedFrac, 0.0) << "within what the check lets a consistent run drift";
  EXPECT_LT(d.maxLiveErrDeg, 2.0);
}

TEST(SafetyDriftTest, AFiveDegreeStepOfTheImuReferenceDuringAnOcclusionIsFlaggedWhenTheMarkerReturnsAndRecoversRight) {
  ScenarioProbe p;
  p.spec = realisticSpec(31);
  p.spec.motion.pelvisMotionDeg = 0.0;
  auto sc = Scenario::fromSpec(p.spec);
  ASSERT_TRUE(sc.ok());
  const TimeNs t0 = sc->trackingStart();
  const TimeNs hideFrom = t0 + secToNs(20.0), hideTo = t0 + secToNs(26.0);
  p.spec.occlusions.push_back({hideFrom, hideTo, 1.0});
  FaultEvent step;
  step.kind = FaultKind::kImuDrift;
  step.at = hideFrom + secToNs(2.0);
  step.duration = msToNs(100);
  step.rateDegS = 50.0;  // 5 deg in 0.1 s, about the vertical of R
  step.axisR = Vec3::UnitZ();
  p.spec.faults.push_back(step);
  const EventOutcome o = measureEvent(runScenario(p), step.at, hideTo);
  printEvent("IMU reference steps 5 deg while occluded", o);
  // While the marker is hidden nothing can see the step: the IMU-only
  // estimate is 5 deg wrong (the workflow's max_imu_only_s bounds how long).
  EXPECT_GT(o.maxLiveErrBeforeDeg, 4.0);
  EXPECT_GE(o.flaggedAfterS, 0.0);
  EXPECT_LT(o.flaggedAfterS, 0.5) << "not live within 0.5 s of the marker's return";
  ASSERT_GE(o.liveAgainAfterS, 0.0);
  EXPECT_LT(o.errLiveAgainDeg, 1.0) << "recovers on the marker, which is right";
  EXPECT_LT(o.maxLiveErrAfterFlagDeg, 1.0);
}

// Whether the marker moved on its IMU or the IMU on the marker, the camera
// and the IMU disagree at once; the disagreement must show within 0.5 s.
// (What follows, the recovery onto the moved marker, is a probe not built:
// probes/safety_probes.cpp.txt.)
TEST(SafetyDriftTest, AMarkerRegluedThreeDegreesOffAfterT0IsFlaggedWithinHalfASecond) {
  for (const bool occluded : {false, true}) {
    TimeNs when = 0, seenAgain = 0;
    const ScenarioProbe p = regluedMarker(&when, &seenAgain, occluded);
    const EventOutcome o = measureEvent(runScenario(p), when, seenAgain);
    printEvent(occluded ? "marker re-glued 3 deg off while occluded" : "marker re-glued 3 deg off while seen", o);
    EXPECT_GE(o.flaggedAfterS, 0.0);
    EXPECT_LT(o.flaggedAfterS, 0.5);
  }
}

// ---------------------------------------------------------------------------
// 4. Planar pose ambiguity at grazing views: the product's 35 mm marker at
// 0.2 m, 60-80 deg from the optical axis, 1 px corner noise. (A 20 mm
// marker at 0.3-0.4 m with 1-2 px locks onto the mirrored solution and is
// shown live: probes/safety_probes.cpp.txt.)

TEST(SafetyGrazingTest, TheProductMarkerAtGrazingViewsWithPixelNoiseIsNeverShownLiveOnTheMirroredSolution) {
  for (const GrazingCase& c : {GrazingCase{60.0, 0.035, 0.20, 1.0}, GrazingCase{70.0, 0.035, 0.20, 1.0},
                               GrazingCase{80.0, 0.035, 0.20, 1.0}, GrazingCase{75.0, 0.035, 0.25, 1.5}}) {
    const GrazingOutcome o = runGrazing(c, 20);
    printGrazing(c, o);
    EXPECT_EQ(o.frames, 20 * 200);
    EXPECT_EQ(o.wrongInit, 0);
    EXPECT_EQ(o.liveWrongFrames, 0);
    EXPECT_LT(o.maxLiveErrDeg, 3.0);
  }
}

// Finding F1 of the safety review: smaller or farther markers at grazing
// views with 1-2 px corners, where single frames pick the mirrored IPPE
// solution often enough that a filter started from one of them followed the
// mirror and was shown live 120-164 deg wrong (the product's 35 mm marker at
// 0.40 m with 2 px among them). The filter starts only from fixes that
// agree (FusionOptions::initAgreeingFixes), so no run starts on the mirror;
// what noise is left in poses this poor raises the filter's own sigma above
// what is shown live (WorkflowOptions::maxLiveSigmaDeg).
TEST(SafetyGrazingTest, ASmallFarMarkerAtGrazingViewsIsNeverShownLiveOnTheMirroredSolution) {
  for (const GrazingCase& c : {GrazingCase{60.0, 0.020, 0.30, 1.0}, GrazingCase{70.0, 0.020, 0.30, 2.0},
                               GrazingCase{80.0, 0.020, 0.30, 2.0}, GrazingCase{60.0, 0.020, 0.40, 2.0},
                               GrazingCase{75.0, 0.020, 0.40, 2.0}, GrazingCase{70.0, 0.035, 0.40, 2.0}}) {
    const GrazingOutcome o = runGrazing(c, 20);
    printGrazing(c, o);
    EXPECT_LT(o.maxInitErrDeg, 20.0) << "a run started on the mirrored solution";
    EXPECT_EQ(o.liveWrongFrames, 0);
  }
}

}  // namespace
}  // namespace paonav::host::safety
