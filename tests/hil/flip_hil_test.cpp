// hil 5: near-frontal marker views, where plain IPPE's lowest-error solution
// flips between the two mirror poses; the IMU-guided choice must not.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "hil_checks.h"
#include "paonav/common/noise.h"
#include "paonav/host/pose/planar_pose.h"

namespace paonav::hil {
namespace {

const std::string kScenario = [] {
  ShortWorkflow w;
  w.name = "hil-flip";
  w.seed = 19;
  w.reorientations = 10;
  w.reorientHoldS = 1.6;
  w.motionExtra = "reorient_min_deg = 2.0\nreorient_max_deg = 7.0\nmarker_tilt_deg = 3.0\nmarker_distance_m = 0.22\n";
  w.tables = "[camera]\npixel_noise = 3.0\n";
  return scenarioToml(w);
}();

TEST(HilFlip, NearFrontalViewsFlipPlainIppeButNotTheReportedAngles) {
  auto scenario = parseToml(kScenario, "flip.toml");
  ASSERT_TRUE(scenario.ok());
  auto sc = Scenario::fromToml(*scenario);
  ASSERT_TRUE(sc.ok()) << sc.error().describe();

  // First show that the scenario is hard: plain IPPE (lowest reprojection
  // error, no prediction) on the true corners with 0.3 px noise.
  const CameraIntrinsics cam = sc->spec().camera.intrinsics.scaled(960, 540);
  int flips = 0, trials = 0;
  for (const Phase* hold : sc->phasesOfKind(PhaseKind::kReorientHold)) {
    const GroundTruth g = sc->truth(hold->mid());
    for (int k = 0; k < 20; ++k, ++trials) {
      std::array<Eigen::Vector2d, 4> corners;
      const auto obj = markerCorners(sc->spec().marker.sizeM);
      for (int c = 0; c < 4; ++c) {
        const uint64_t idx = static_cast<uint64_t>(hold->index * 1000 + k * 4 + c);
        corners[c] = *cam.project(g.cameraMarker.apply(obj[c])) +
                     0.3 * Eigen::Vector2d(gaussian(3, 1, 2 * idx), gaussian(3, 1, 2 * idx + 1));
      }
      auto pose = host::estimatePlanarPose(corners, sc->spec().marker.sizeM, cam, std::nullopt);
      ASSERT_TRUE(pose.ok());
      if (rad2deg(angleBetween(pose->solutions[0].cameraMarker.q, g.cameraMarker.q)) > 3.0) ++flips;
    }
  }
  std::ostringstream f;
  f << "plain IPPE picks the wrong mirror pose in " << flips << " of " << trials << " noisy views";
  EXPECT_GT(flips, trials / 20) << "the scenario must challenge plain IPPE";

  auto sys = LoopbackSystem::startTracking("flip", kScenario);
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;
  s.sleepUntilScenario(nsToSec(s.scenario().duration()) - 0.3);

  double maxJumpRI = 0, maxJumpRA = 0;
  int live = 0;
  const v1::NavState* prev = nullptr;
  const auto nav = s.nav();
  for (const NavSample& n : nav) {
    if (!n.nav.live()) {
      prev = nullptr;
      continue;
    }
    ++live;
    if (prev) {
      maxJumpRI = std::max(maxJumpRI, std::abs(n.nav.current().radiographic().inclination_deg() -
                                               prev->current().radiographic().inclination_deg()));
      maxJumpRA = std::max(maxJumpRA, std::abs(n.nav.current().radiographic().anteversion_deg() -
                                               prev->current().radiographic().anteversion_deg()));
    }
    prev = &n.nav;
  }
  const SpanError e = spanError(s, nav, s.phaseStartS("reorient-1"), s.phaseEndS("reorient-10"));
  f << "; paonavd: largest jump between consecutive live states RI " << maxJumpRI << " deg, RA " << maxJumpRA
    << " deg over " << live << " states; max error vs truth RI " << e.maxRI << ", RA " << e.maxRA;
  report("flip", f.str());
  ASSERT_GT(live, 1000) << s.logs();
  EXPECT_LE(maxJumpRI, 5.0);
  EXPECT_LE(maxJumpRA, 5.0);
}

}  // namespace
}  // namespace paonav::hil
