// hil 2: the marker leaves the camera's view for more than 10 s of
// reorientations; the IMU carries on with the scenario's yaw drift.
#include <gtest/gtest.h>

#include <sstream>

#include "hil_checks.h"

namespace paonav::hil {
namespace {

const std::string kScenario = [] {
  ShortWorkflow w;
  w.name = "hil-occlusion";
  w.seed = 11;
  w.reorientHoldS = 1.6;
  w.tables =
      "[imu]\nyaw_drift_deg_per_min = 1.0\n"
      "[[occlusion]]\nphase = \"reorient-move-3\"\nend_phase = \"reorient-6\"\nfraction = 1.0\n";
  return scenarioToml(w);
}();

TEST(HilOcclusion, ImuCarriesTheEstimateWithinTwoDegreesAndOpticalTrackingReturns) {
  auto sys = LoopbackSystem::startTracking("occlusion", kScenario);
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;

  const double from = s.phaseStartS("reorient-move-3");
  const double to = s.phaseEndS("reorient-6");
  ASSERT_GE(to - from, 10.0) << "the occlusion must last at least 10 s";
  s.sleepUntilScenario(nsToSec(s.scenario().duration()) - 0.3);
  const auto nav = s.nav();

  // Give detection a few frames at either edge of the occlusion.
  const SpanError before = spanError(s, nav, s.phaseStartS("reorient-2"), from);
  const SpanError during = spanError(s, nav, from + 0.4, to);
  const SpanError after = spanError(s, nav, s.phaseStartS("reorient-7"), s.phaseEndS("reorient-8"));
  std::ostringstream f;
  f << "occluded " << (to - from) << " s: max error RI " << during.maxRI << " deg, RA " << during.maxRA
    << " deg over " << during.live << " live states (" << during.imuOnly << " IMU-only); before "
    << before.optical << " optical states, after " << after.optical;
  report("occlusion", f.str());
  ASSERT_GT(during.samples, 500) << s.logs();
  EXPECT_EQ(during.live, during.samples) << "the IMU must keep the output live while the marker is hidden";
  EXPECT_GT(during.imuOnly, during.samples * 9 / 10) << "mode must be TRACKING_IMU_ONLY while occluded";
  EXPECT_LE(during.maxRI, 2.0);
  EXPECT_LE(during.maxRA, 2.0);
  EXPECT_GT(before.optical, 0);
  EXPECT_GT(after.optical, after.samples / 2) << "optical tracking must come back";
}

}  // namespace
}  // namespace paonav::hil
