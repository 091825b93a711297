// hil 1: the whole surgical workflow — calibration poses, APP registration,
// t0, 20 random reorientations (the paper's protocol) — through the three
// real programs, checked against the scenario's ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "hil_checks.h"
#include "paonav/common/proto_util.h"

namespace paonav::hil {
namespace {

const std::string kScenario = [] {
  ShortWorkflow w;
  w.name = "hil-workflow";
  w.seed = 7;
  w.calibrationPoses = 12;
  w.reorientations = 20;
  w.reorientHoldS = 1.6;
  return scenarioToml(w);
}();

TEST(HilWorkflow, CalibrationRegistrationAndTwentyReorientationsWithinOneDegree) {
  auto sys = LoopbackSystem::startTracking("workflow", kScenario);
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;
  const v1::CalibrationResult& cal = s.workflow().calibration.calibration();
  auto qAI = fromProto(cal.q_a_i());
  ASSERT_TRUE(qAI.ok());
  const double calErr = rad2deg(angleBetween(*qAI, s.scenario().spec().qAI));
  std::ostringstream cf;
  cf << "calibration residual " << cal.residual_deg() << " deg, standard error " << cal.standard_error_deg()
     << " deg, " << cal.pairs() << " pairs, recovered R_A_I " << calErr << " deg from truth";
  report("workflow", cf.str());
  EXPECT_GT(cal.pairs(), 3u);
  EXPECT_LT(calErr, 0.5) << "recovered IMU-to-marker rotation";

  s.sleepUntilScenario(nsToSec(s.scenario().duration()) - 0.5);
  const auto nav = s.nav();
  double sumI = 0, sumA = 0, maxI = 0, maxA = 0;
  int holds = 0;
  for (const Phase* hold : s.scenario().phasesOfKind(PhaseKind::kReorientHold)) {
    const HoldError e = holdError(s, nav, *hold);
    ASSERT_GT(e.samples, 20) << "reorientation " << e.index << " has no live nav states (" << e.notLive
                             << " not live)\n" << s.logs();
    EXPECT_EQ(e.notLive, 0) << "reorientation " << e.index;
    char line[160];
    std::snprintf(line, sizeof line, "reorientation %2d: RI %.2f (truth %.2f, %+.2f)  RA %.2f (truth %.2f, %+.2f)",
                  e.index, e.measuredRI, e.truthRI, e.errRI(), e.measuredRA, e.truthRA, e.errRA());
    report("workflow", line);
    EXPECT_LE(std::abs(e.errRI()), 1.0) << line;
    EXPECT_LE(std::abs(e.errRA()), 1.0) << line;
    sumI += std::abs(e.errRI());
    sumA += std::abs(e.errRA());
    maxI = std::max(maxI, std::abs(e.errRI()));
    maxA = std::max(maxA, std::abs(e.errRA()));
    ++holds;
  }
  ASSERT_EQ(holds, 20);
  std::ostringstream sum;
  sum << "mean absolute error RI " << sumI / holds << " deg, RA " << sumA / holds << " deg; max RI " << maxI
      << ", RA " << maxA << " (N = " << holds << ")";
  report("workflow", sum.str());
}

}  // namespace
}  // namespace paonav::hil
