#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "paonav/validate/report.h"
#include "paonav/validate/imu_source.h"
#include "paonav/validate/runner.h"

namespace paonav::validate {
namespace {

// A small study run through the whole workflow on rendered frames: every
// mode measures every reorientation, calibration and registration recover the
// truth, the summary is the statistics of the rows it reports, and the fused
// angles are accurate. One test, because the run is the expensive part.
TEST(SmallStudy, RunsTheWorkflowAndSummarisesItsOwnRows) {
  auto doc = parseToml(R"(
name = "small"
reorientations = 4
calibration_poses = 8
[noise]
occlusion_fraction = 0.25
[[case]]
side = "left"
native_inclination_deg = 55
native_anteversion_deg = 8
seed = 11
)", "small.toml");
  ASSERT_TRUE(doc.ok());
  auto study = parseStudy(*doc);
  ASSERT_TRUE(study.ok()) << study.error().describe();
  RunOptions o;
  o.width = 960;
  o.height = 540;
  auto r = runCase(*study, 0, o);
  ASSERT_TRUE(r.ok()) << r.error().describe();
  const CaseResult& result = *r;

  // One of the four reorientations is hidden: the IMU modes measure it, a
  // marker-only system has nothing to show.
  EXPECT_EQ(result.measurements.size(), 4u * study->modes.size());
  for (const Measurement& m : result.measurements) {
    if (m.mode != "marker-only") {
      EXPECT_TRUE(m.valid) << m.mode << " " << m.reorientation;
    }
  }
  int markerOnlyValid = 0;
  for (const Measurement& m : result.measurements) markerOnlyValid += m.mode == "marker-only" && m.valid;
  EXPECT_EQ(markerOnlyValid, 3);

  EXPECT_LT(result.calibrationErrorDeg, 0.5);
  EXPECT_GE(result.calibrationPairs, 4);
  EXPECT_LT(result.registrationErrorDeg, 2.5);  // the study's device error (0.5 deg/axis) dominates

  auto modes = summarise(*study, {result});
  ASSERT_TRUE(modes.ok()) << modes.error().describe();
  const auto j = summaryJson(*study, {result}, *modes);
  for (const ModeSummary& s : *modes) {
    double sumAbsI = 0, sumAbsA = 0, maxI = 0;
    int n = 0;
    for (const Measurement& m : result.measurements) {
      if (m.mode != s.mode || !m.valid) continue;
      sumAbsI += std::abs(m.errorInclinationDeg());
      sumAbsA += std::abs(m.errorAnteversionDeg());
      maxI = std::max(maxI, std::abs(m.errorInclinationDeg()));
      ++n;
    }
    ASSERT_EQ(n, s.mode == "marker-only" ? 3 : 4);
    EXPECT_NEAR(s.inclination.meanAbs, sumAbsI / n, 1e-12) << s.mode;
    EXPECT_NEAR(s.anteversion.meanAbs, sumAbsA / n, 1e-12) << s.mode;
    EXPECT_NEAR(s.inclination.maxAbs, maxI, 1e-12) << s.mode;
    EXPECT_NEAR(j["modes"][s.mode]["mad_inclination_deg"].get<double>(), sumAbsI / n, 1e-12);
    EXPECT_EQ(j["modes"][s.mode]["cases"].size(), 1u);
  }
  for (const Measurement& m : result.measurements) {
    if (m.mode != "mekf") continue;
    EXPECT_LT(std::abs(m.measured.inclinationDeg - m.truth.inclinationDeg), 1.0) << m.reorientation;
    EXPECT_LT(std::abs(m.measured.anteversionDeg - m.truth.anteversionDeg), 1.0) << m.reorientation;
    // The filter's own error and claimed sigma, for the study's NEES bound:
    // an R_C_A error of a fraction of a degree, never exactly zero (the
    // pixel noise is on), and a positive sigma.
    EXPECT_GT(m.filterErrorDeg, 0.0) << m.reorientation;
    EXPECT_LT(m.filterErrorDeg, 1.0) << m.reorientation;
    EXPECT_GT(m.filterSigmaDeg, 0.0) << m.reorientation;
  }
}


Study tinyStudy(double tiltDeg) {
  auto doc = parseToml(R"(
name = "tiny"
reorientations = 3
calibration_poses = 8
modes = ["imu-only", "paper", "paper:frame"]
[noise]
occlusion_fraction = 0.0
[[case]]
side = "right"
seed = 21
)", "tiny.toml");
  Study s = parseStudy(*doc).value();
  s.noise.imuTiltBiasDeg = tiltDeg;
  return s;
}

const Measurement& find(const CaseResult& r, const std::string& mode, int k) {
  for (const Measurement& m : r.measurements)
    if (m.mode == mode && m.reorientation == k) return m;
  throw std::runtime_error("no measurement " + mode);
}

// Issue 15: a tilt bias of 5 degrees left measurements.csv byte-identical,
// because it rotated the IMU's reference frame and cancelled. In the body
// frame it reaches the measurements. And the paper's filter read between
// frames is the IMU alone, read at frame instants it blends the marker in.
TEST(SmallStudy, BodyFrameTiltReachesTheMeasurementsAndThePaperFilterBlendsAtFrames) {
  RunOptions o;
  o.width = 960;
  o.height = 540;
  auto clean = runCase(tinyStudy(0.0), 0, o);
  auto tilted = runCase(tinyStudy(5.0), 0, o);
  ASSERT_TRUE(clean.ok()) << clean.error().describe();
  ASSERT_TRUE(tilted.ok()) << tilted.error().describe();
  double tiltEffect = 0, frameVsImu = 0, displayVsImu = 0;
  for (int k = 1; k <= 3; ++k) {
    const Measurement& a = find(*clean, "imu-only", k);
    const Measurement& b = find(*tilted, "imu-only", k);
    ASSERT_TRUE(a.valid && b.valid);
    tiltEffect = std::max({tiltEffect, std::abs(a.measured.inclinationDeg - b.measured.inclinationDeg),
                           std::abs(a.measured.anteversionDeg - b.measured.anteversionDeg)});
    const Measurement& p = find(*clean, "paper", k);
    const Measurement& pf = find(*clean, "paper:frame", k);
    displayVsImu = std::max(displayVsImu, std::abs(p.measured.inclinationDeg - a.measured.inclinationDeg));
    frameVsImu = std::max(frameVsImu, std::abs(pf.measured.inclinationDeg - a.measured.inclinationDeg) +
                                          std::abs(pf.measured.anteversionDeg - a.measured.anteversionDeg));
  }
  EXPECT_GT(tiltEffect, 0.05);
  EXPECT_LT(displayVsImu, 1e-3);  // between frames: the next IMU prediction overwrote the update
  EXPECT_GT(frameVsImu, 0.01);    // at the frame: the update's blend
}

// The product's IMU path: the simulated chip at register level read by the
// real driver gives the model's orientation in the chip's re-zeroed
// reference, quantised to 2^-14, with the chip's own calibration status.
TEST(ImuSource, RegisterPathGivesTheModelsSamplesQuantised) {
  const Scenario sc = Scenario::builtIn();
  auto model = ImuSource::create(sc, false);
  auto regs = ImuSource::create(sc, true);
  ASSERT_TRUE(model.ok() && regs.ok()) << (regs.ok() ? "" : regs.error().describe());
  double maxErr = 0;
  int got = 0;
  for (TimeNs t = 0; t < secToNs(5.0); t += msToNs(10)) {
    auto a = (*model)->sample(t);
    auto b = (*regs)->sample(t);
    if (!b) continue;
    ++got;
    EXPECT_EQ(b->t, a->t);
    const double e = rad2deg(angleBetween((*regs)->referenceFix() * a->qRI, b->qRI));
    maxErr = std::max(maxErr, e);
  }
  EXPECT_GT(got, 450);
  EXPECT_LT(maxErr, 0.03);       // 2^-14 per component is ~0.007 deg per axis
  EXPECT_GT(maxErr, 1e-5);       // but not the model's exact value
}

}  // namespace
}  // namespace paonav::validate
