// hil 7 (issue 11): the real programs, the devices lying about time and
// motion, in one run (the workflow to tracking is the expensive part):
// - one IMU sample, then one frame, stamped 10 s in the future while the
//   fragment moves (scenario faults imu_timestamp_glitch and
//   camera_timestamp_glitch: the simulated devices' clocks glitch): the
//   output is live and right again within 0.5 s, or not live with a reason;
//   never frozen and live;
// - the marker's IMU turning away from what the camera sees at 5 deg/s
//   (imu_drift: quaternion and gyro together, so the stream is consistent
//   with itself and only the camera can contradict it): not live, with the
//   disagreement named, within 2 s of the drift's start. Until it is flagged
//   (and in each burst of live states after, as the filter re-anchors on the
//   camera and the IMU pulls away again) the fused output follows the IMU
//   while the innovation gate refuses the camera's fixes, so the error shown
//   live is what the drift reaches within the detection latency: bounded
//   here by kMaxLiveErrorDeg (0.7 s of drift), measured and reported.
#include <gtest/gtest.h>

#include <sstream>

#include "hil_checks.h"

namespace paonav::hil {
namespace {

constexpr double kDriftDegS = 5.0, kDriftOffsetS = 0.3, kDriftS = 3.0, kGlitchOffsetS = 0.2;
constexpr double kMaxLiveErrorDeg = kDriftDegS * 0.7;

const std::string kScenario = [] {
  ShortWorkflow w;
  w.name = "hil-trust";
  w.seed = 19;
  w.reorientations = 4;
  w.reorientHoldS = 2.5;
  std::ostringstream t;
  // 5 ms: one IMU sample (100 Hz); 20 ms: one frame (30 fps).
  t << "[[fault]]\nkind = \"imu_timestamp_glitch\"\nphase = \"reorient-move-1\"\noffset_s = " << kGlitchOffsetS
    << "\nduration_s = 0.005\nahead_s = 10.0\n"
    << "[[fault]]\nkind = \"camera_timestamp_glitch\"\nphase = \"reorient-move-2\"\noffset_s = " << kGlitchOffsetS
    << "\nduration_s = 0.02\nahead_s = 10.0\n"
    << "[[fault]]\nkind = \"imu_drift\"\nphase = \"reorient-3\"\noffset_s = " << kDriftOffsetS
    << "\nduration_s = " << kDriftS << "\nrate_deg_s = " << kDriftDegS << "\n";
  w.tables = t.str();
  return scenarioToml(w);
}();

double errorDeg(const LoopbackSystem& s, const v1::NavState& n) {
  const auto truth = truthAt(s, n);
  return std::max(std::abs(n.current().radiographic().inclination_deg() - truth.radiographic.inclinationDeg),
                  std::abs(n.current().radiographic().anteversion_deg() - truth.radiographic.anteversionDeg));
}

// After a glitched sample at `glitch` (scenario s): live states from 0.5 s
// on must be right, states that are not live must say why.
struct GlitchOutcome {
  int live = 0, wrongLive = 0, notLive = 0, silentNotLive = 0;
  uint64_t rejectedBefore = 0, rejectedAfter = 0;
};
GlitchOutcome afterGlitch(const LoopbackSystem& s, const std::vector<NavSample>& nav, double glitch, bool marker) {
  GlitchOutcome o;
  for (const NavSample& n : nav) {
    const double t = scenarioSeconds(s, n);
    const auto& link = marker ? n.nav.marker() : n.nav.tracker();
    if (t < glitch - 0.2) o.rejectedBefore = link.rejected();
    if (t < glitch || t >= glitch + 2.0) continue;
    o.rejectedAfter = link.rejected();
    if (!n.nav.live()) {
      ++o.notLive;
      o.silentNotLive += n.nav.reason().empty() ? 1 : 0;
      continue;
    }
    if (t < glitch + 0.5) continue;
    ++o.live;
    if (errorDeg(s, n.nav) > 2.0) ++o.wrongLive;
  }
  return o;
}

TEST(HilTrust, ClockGlitchesStayRightAndADriftingImuIsNotLiveWithinTwoSeconds) {
  auto sys = LoopbackSystem::startTracking("trust", kScenario);
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;
  const double imuGlitch = s.phaseStartS("reorient-move-1") + kGlitchOffsetS;
  const double frameGlitch = s.phaseStartS("reorient-move-2") + kGlitchOffsetS;
  const double driftStart = s.phaseStartS("reorient-3") + kDriftOffsetS;
  s.sleepUntilScenario(driftStart + kDriftS + 0.5);
  const auto nav = s.nav();

  for (const auto& [name, at, marker] : {std::tuple{"IMU sample", imuGlitch, true},
                                         std::tuple{"frame", frameGlitch, false}}) {
    const GlitchOutcome o = afterGlitch(s, nav, at, marker);
    std::ostringstream g;
    g << "one " << name << " stamped 10 s ahead while the fragment moves: " << o.rejectedAfter - o.rejectedBefore
      << " refused; over the next 2 s " << o.notLive << " states not live (" << o.silentNotLive << " without a reason), "
      << o.live << " live after 0.5 s of which " << o.wrongLive << " more than 2 deg off";
    report("trust-glitch", g.str());
    EXPECT_GE(o.rejectedAfter - o.rejectedBefore, 1u) << name << ": the glitched sample was not refused\n" << s.logs();
    EXPECT_GT(o.live, 50) << name << ": the real stream was locked out";
    EXPECT_EQ(o.wrongLive, 0) << name << ": live and wrong (frozen?) after the glitch";
    EXPECT_EQ(o.silentNotLive, 0) << name;
  }

  int liveBefore = 0, liveBeforeFlag = 0, liveAfterFlag = 0, wrongLive = 0;
  double flaggedAfterS = -1.0, worstBeforeFlagDeg = 0.0, worstAfterFlagDeg = 0.0;
  std::string reason;
  double lastFlagS = -1.0;
  for (const NavSample& n : nav) {
    const double t = scenarioSeconds(s, n);
    if (t >= driftStart && !n.nav.live() && n.nav.reason().find("disagree") != std::string::npos) lastFlagS = t - driftStart;
    if (t >= driftStart - 2.0 && t < driftStart) liveBefore += trackingLive(n.nav) ? 1 : 0;
    if (t < driftStart || t >= driftStart + kDriftS) continue;
    if (flaggedAfterS < 0 && !n.nav.live() && n.nav.reason().find("disagree") != std::string::npos) {
      flaggedAfterS = t - driftStart;
      reason = n.nav.reason();
    }
    if (!n.nav.live()) continue;
    (flaggedAfterS < 0 ? liveBeforeFlag : liveAfterFlag) += 1;
    const double e = errorDeg(s, n.nav);
    double& worst = flaggedAfterS < 0 ? worstBeforeFlagDeg : worstAfterFlagDeg;
    worst = std::max(worst, e);
    if (e > kMaxLiveErrorDeg) ++wrongLive;
  }
  std::ostringstream f;
  f << "IMU drifting " << kDriftDegS << " deg/s from the camera: not live (camera/IMU disagreement) after "
    << flaggedAfterS << " s; live states during the drift: " << liveBeforeFlag << " before the flag, "
    << liveAfterFlag << " after (last flagged at " << lastFlagS << " s); worst live error " << worstBeforeFlagDeg
    << " deg before the flag, " << worstAfterFlagDeg << " deg after; reason \"" << reason << "\"";
  report("trust-drift", f.str());
  EXPECT_GT(liveBefore, 50) << "tracking must be live before the drift\n" << s.logs();
  ASSERT_GE(flaggedAfterS, 0.0) << "a drifting IMU was never flagged\n" << s.logs();
  EXPECT_LE(flaggedAfterS, 2.0);
  EXPECT_EQ(wrongLive, 0) << "live during the drift more than " << kMaxLiveErrorDeg << " deg off";
}

}  // namespace
}  // namespace paonav::hil
