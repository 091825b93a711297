// Probes of the accuracy claims (issue 15), written by an adversarial review
// of the validation study. Each test states what the study claims
// and checks it; a failing test is an open finding, not a flaky one. The
// rendered runs are small (one case, a few reorientations, 960x540).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "paonav/host/fusion/orientation_filter.h"
#include "paonav/validate/runner.h"
#include "paonav/validate/study.h"

namespace paonav::validate {
namespace {

Study loadRepoStudy(const std::string& name) {
  auto s = loadStudy(std::string(PAONAV_SOURCE_DIR) + "/tools/validate/studies/" + name);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().describe());
  return s.ok() ? *s : Study{};
}

// README ("Error sources in the simulation"): "each drawn per case from the
// case seed: ... IMUPLUS heading drift". The study copies one rate, with one
// sign, into every case: the drift is a constant of the study, not a draw.
TEST(AccuracyAdversary, HeadingDriftRateIsDrawnPerCase) {
  const Study s = loadRepoStudy("realistic.toml");
  ASSERT_GE(s.cases.size(), 2u);
  std::vector<double> rates;
  for (const StudyCase& c : s.cases) {
    auto sc = scenarioForCase(s, c);
    ASSERT_TRUE(sc.ok()) << sc.error().describe();
    rates.push_back(sc->spec().imu.yawDriftDegPerMin);
  }
  const auto [lo, hi] = std::minmax_element(rates.begin(), rates.end());
  EXPECT_GT(*hi - *lo, 0.0) << "every case drifts at exactly " << *lo << " deg/min";
}

// A tiny study with every error source off: what a probe changes is the only
// difference between two runs.
Study quietStudy(const std::string& modes) {
  auto doc = parseToml("name = \"probe\"\nreorientations = 4\ncalibration_poses = 8\nmodes = [" + modes +
                           "]\n[noise]\npixel_noise = 2.0\nblur_sigma_px = 0.7\nimu_orientation_noise_deg = 0\n"
                           "imu_tilt_bias_deg = 0\nyaw_drift_deg_per_min = 0\nimu_latency_ms = 0\n"
                           "registration_tolerance_deg = 0\nreference_noise_deg = 0\n"
                           "reference_registration_deg = 0\nocclusion_fraction = 0.0\n"
                           "[[case]]\nside = \"right\"\nseed = 31\n",
                       "probe.toml");
  EXPECT_TRUE(doc.ok());
  auto s = parseStudy(*doc);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().describe());
  return *s;
}

CaseResult run(const Study& s) {
  RunOptions o;
  o.width = 960;
  o.height = 540;
  auto r = runCase(s, 0, o);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().describe());
  return r.ok() ? *r : CaseResult{};
}

// The largest change of a mode's measured angles between two runs, degrees.
double largestChange(const CaseResult& a, const CaseResult& b, const std::string& mode) {
  std::map<int, AnglePair> first;
  for (const Measurement& m : a.measurements)
    if (m.mode == mode && m.valid) first[m.reorientation] = m.measured;
  double d = 0;
  for (const Measurement& m : b.measurements) {
    if (m.mode != mode || !m.valid || !first.count(m.reorientation)) continue;
    const AnglePair& p = first[m.reorientation];
    d = std::max({d, std::abs(m.measured.inclinationDeg - p.inclinationDeg),
                  std::abs(m.measured.anteversionDeg - p.anteversionDeg)});
  }
  return d;
}

// The what-if "IMU on the tracking unit" (runner.cpp, pelvisImu) gives the
// pelvis IMU the marker IMU's own heading drift rate, so the two drift in
// lockstep and the drift cancels exactly in R_C_I = R_C_R' R_R'_R R_R_I. Two
// BNO055s drift independently: with the marker hidden, an IMU-only estimate
// through the pelvis IMU must feel heading drift during tracking about as
// much as one without it.
TEST(AccuracyAdversary, PelvisImuWhatIfDriftsIndependentlyOfTheMarkerImu) {
  const std::string modes = "\"imu-only\", \"imu-only:pelvis-imu\"";
  const CaseResult still = run(quietStudy(modes));
  Study s = quietStudy(modes);
  s.noise.yawDriftDegPerMin = 6.0;
  const CaseResult drifting = run(s);
  const double plain = largestChange(still, drifting, "imu-only");
  const double pelvis = largestChange(still, drifting, "imu-only:pelvis-imu");
  ASSERT_GT(plain, 0.2) << "the drift did not reach plain imu-only: the probe says nothing";
  EXPECT_GT(pelvis, 0.3 * plain) << "heading drift moved imu-only by " << plain << " deg but imu-only:pelvis-imu by "
                                 << pelvis << " deg: the two IMUs drift in lockstep";
}

// README / paper_filter.cpp: "R_C_R is fixed at the first optical fix, as
// the paper's mapping is" and the paper filter has no gate (eqs. 16-22: every
// detected marker is an update). The implementation gates and, after 15
// gated frames, re-initialises from the marker, which re-aligns R_C_R: after
// pelvis motion or drift the "paper" mode recovers in a way the printed
// filter cannot, so the study's paper figures are not the paper's filter.
// The probe runs the filter with the options the study's paper modes use
// (fusionOptionsForMode): the finding is about the study's "paper" rows; the
// host's own default FusionOptions (the product's --fusion paper) keep their
// gate, which is the filter owner's choice, not the study's.
TEST(AccuracyAdversary, PaperFilterKeepsItsFirstAlignment) {
  const host::FusionOptions o = fusionOptionsForMode(*parseModeSpec("paper"));
  auto f = host::makeOrientationFilter(o);
  ASSERT_TRUE(f->setCalibration(Quat::Identity()).ok());
  const Quat qRI = expQuat(Vec3(0.1, 0.2, 0.3));
  const Quat z0 = expQuat(Vec3(3.0, 0.1, 0.0));
  TimeNs t = kNsPerSec;
  ASSERT_TRUE(f->propagate(t, qRI).ok());
  ASSERT_TRUE(f->update({t, z0, 0.5}).ok());
  const Quat firstAlignment = f->estimate().qCR;
  // The camera moved with the pelvis by 5 degrees; the marker IMU did not turn.
  const Quat moved = (expQuat(Vec3(0.0, deg2rad(5.0), 0.0)) * z0).normalized();
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(f->propagate(t += 33 * kNsPerMs, qRI).ok());
    ASSERT_TRUE(f->update({t, moved, 0.5}).ok());
  }
  EXPECT_LT(rad2deg(angleBetween(f->estimate().qCR, firstAlignment)), 0.01)
      << "the paper mode re-aligned R_C_R by " << rad2deg(angleBetween(f->estimate().qCR, firstAlignment))
      << " deg after " << f->estimate().reinitialisations << " re-initialisation(s)";
}

}  // namespace
}  // namespace paonav::validate
