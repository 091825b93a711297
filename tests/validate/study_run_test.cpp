#include <gtest/gtest.h>

#include <cmath>

#include "paonav/validate/report.h"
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
  }
}

}  // namespace
}  // namespace paonav::validate
