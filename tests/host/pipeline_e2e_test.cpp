// End to end over the built-in scenario: rendered frames from the tracker's
// scene renderer and the scenario's IMU stream through the whole Pipeline,
// as paonavd runs it: calibration (pair collector + Park-Martin) ->
// APP registration -> tracking reference at t0 -> every reorientation,
// checked against the scenario's true acetabular angles.

#include <gtest/gtest.h>

#include <cstdio>

#include "paonav/common/scenario.h"
#include "paonav/host/calibration/hand_eye.h"
#include "paonav/host/calibration/pair_collector.h"
#include "paonav/host/pipeline.h"
#include "paonav/host/pose/planar_pose.h"
#include "paonav/host/registration/app_registration.h"
#include "paonav/host/tracking/tracking_reference.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace paonav::host {
namespace {

class PipelineEndToEndFusion : public ::testing::TestWithParam<FusionKind> {};

TEST_P(PipelineEndToEndFusion, CalibrateRegisterTrackAndMatchTheTrueAnglesOnRenderedFrames) {
  const Scenario sc = Scenario::builtIn();
  auto renderer = tracker::sim::SceneRenderer::create(sc, 1280, 720);
  ASSERT_TRUE(renderer.ok()) << renderer.error().describe();
  PipelineOptions po;
  po.intrinsics = renderer->intrinsics();
  po.dictionary = sc.spec().marker.dictionary;
  po.markerId = sc.spec().marker.id;
  po.markerSizeM = sc.spec().marker.sizeM;
  po.fusion = GetParam();
  auto pipeline = Pipeline::create(po);
  ASSERT_TRUE(pipeline.ok()) << pipeline.error().describe();
  Pipeline& p = **pipeline;

  const Phase* reg = sc.findPhase("registration");
  const Phase* transfer = sc.findPhase("transfer-registration");
  const TimeNs t0 = sc.trackingStart();
  PairCollector collector;
  std::vector<ImuMeasurement> imuLog;
  std::optional<Quat> qAI;
  std::optional<RegistrationResult> registration;
  std::optional<TrackingReference> reference;

  const TimeNs frameDt = kNsPerSec / 15;
  TimeNs tImu = 0;
  uint64_t frameIndex = 0, found = 0, roi = 0, fused = 0, imuOverruled = 0;
  double worstRi = 0.0, worstRa = 0.0, sumRi = 0.0, sumRa = 0.0;
  int holds = 0;
  const auto holdsList = sc.phasesOfKind(PhaseKind::kReorientHold);
  size_t nextHold = 0;

  for (TimeNs t = 0; t < sc.duration(); t += frameDt, ++frameIndex) {
    for (; tImu <= t + 10 * kNsPerMs; tImu += 10 * kNsPerMs) {
      const ImuReading r = sc.imuReading(tImu);
      ImuMeasurement m;
      m.t = r.t;
      m.qRI = r.qRI;
      m.angularRateI = r.angularRateI;
      const int cal = nsToSec(r.t) > sc.spec().imu.calibrationSettleS ? 3 : 1;
      m.calibSys = m.calibGyro = m.calibAccel = cal;
      if (p.addImu(m).ok()) imuLog.push_back(m);
    }
    const tracker::sim::RenderedFrame rf = renderer->render(t, frameIndex);
    const FrameInput in{t, {rf.image.data, rf.image.cols, rf.image.rows, static_cast<int>(rf.image.step)}};
    auto fr = p.addFrame(in);
    ASSERT_TRUE(fr.ok()) << fr.error().describe();
    found += fr->found;
    roi += fr->mode == DetectionMode::kRoi;
    fused += fr->fused;
    imuOverruled += fr->choseByImu;

    // 1. Calibration: the collector takes the pairs, solved when the marker leaves.
    if (!qAI && t < transfer->start && fr->poseValid) {
      CalibrationObservation o;
      o.t = t;
      o.qCA = fr->cameraMarker.q;
      o.reprojectionErrorPx = fr->reprojectionErrorPx;
      o.ambiguous = fr->ambiguous;
      if (fr->imuAvailable) o.qRI = fr->qRIAtFrame;
      o.imuMotionDeg = p.imuMotionDeg(t, 0.5);
      ASSERT_TRUE(collector.offer(o).ok());
    }
    if (!qAI && t >= transfer->start) {
      auto he = calibrateHandEye(collector.pairs());
      ASSERT_TRUE(he.ok()) << he.error().describe() << " (" << collector.pairs().size() << " pairs)";
      std::printf("calibration: %zu pairs, X error %.3f deg, residual %.3f deg, leave-one-out RMS %.3f deg, spread %.2f\n",
                  collector.pairs().size(), rad2deg(angleBetween(he->qAI, sc.spec().qAI)), he->residualRmsDeg,
                  he->leaveOneOutRmsDeg, he->axisSpread);
      EXPECT_LT(rad2deg(angleBetween(he->qAI, sc.spec().qAI)), 0.6);
      ASSERT_TRUE(p.setCalibration(he->qAI).ok());
      qAI = he->qAI;
    }
    // 2. Registration at the end of the still registration phase.
    if (qAI && !registration && t >= reg->end - 200 * kNsPerMs) {
      std::vector<ImuMeasurement> w;
      for (const auto& m : imuLog)
        if (m.t >= reg->end - 2200 * kNsPerMs && m.t <= reg->end - 200 * kNsPerMs) w.push_back(m);
      auto rr = registerApp(w, qAI);
      ASSERT_TRUE(rr.ok()) << rr.error().describe();
      registration = *rr;
    }
    // 3. Tracking reference at t0.
    if (registration && !reference && t >= t0) {
      const NavEstimate e = p.estimate(t);
      ASSERT_TRUE(e.valid) << "fusion initialised by the attach phase";
      EXPECT_TRUE(e.optical);
      auto ref = TrackingReference::create(registration->qRP, *p.imuAt(t), *qAI, e.qCA,
                                           {sc.spec().plan.side, sc.spec().plan.nativeRadiographic});
      ASSERT_TRUE(ref.ok());
      reference = *ref;
    }
    // 4. Every reorientation held: the angles against the truth.
    if (reference && nextHold < holdsList.size() && t >= holdsList[nextHold]->mid()) {
      const NavEstimate e = p.estimate(t);
      const auto ours = reference->angles(e.qCA).value();
      const auto truth = sc.acetabularOrientation(t);
      const double dRi = std::abs(ours.radiographic.inclinationDeg - truth.radiographic.inclinationDeg);
      const double dRa = std::abs(ours.radiographic.anteversionDeg - truth.radiographic.anteversionDeg);
      worstRi = std::max(worstRi, dRi);
      worstRa = std::max(worstRa, dRa);
      sumRi += dRi;
      sumRa += dRa;
      ++holds;
      if (dRi > 1.0 || dRa > 1.0)
        std::printf("  %s: RI %.2f vs %.2f, RA %.2f vs %.2f, optical %d, sigma %.2f\n", holdsList[nextHold]->name.c_str(),
                    ours.radiographic.inclinationDeg, truth.radiographic.inclinationDeg,
                    ours.radiographic.anteversionDeg, truth.radiographic.anteversionDeg, e.optical, e.sigmaDeg);
      ++nextHold;
    }
  }
  const PipelineCounters c = p.counters();
  std::printf("e2e: %llu frames, found %llu (roi %llu), fused %llu, IMU overruled IPPE %llu, missed %llu\n",
              static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(found),
              static_cast<unsigned long long>(roi), static_cast<unsigned long long>(fused),
              static_cast<unsigned long long>(imuOverruled), static_cast<unsigned long long>(c.detectionsMissed));
  std::printf("e2e %s: %d reorientations, radiographic inclination error mean %.3f / worst %.3f deg, anteversion mean "
              "%.3f / worst %.3f deg\n",
              fusionKindName(GetParam()), holds, sumRi / std::max(holds, 1), worstRi, sumRa / std::max(holds, 1), worstRa);
  ASSERT_TRUE(reference.has_value());
  EXPECT_EQ(holds, static_cast<int>(holdsList.size()));
  EXPECT_GT(roi, found / 2) << "ROI mode carries the tracking after the first find";
  EXPECT_LT(worstRi, 1.0);
  EXPECT_LT(worstRa, 1.0);
  EXPECT_LT(sumRi / holds, 0.5);
  EXPECT_LT(sumRa / holds, 0.5);
}

INSTANTIATE_TEST_SUITE_P(Filters, PipelineEndToEndFusion, ::testing::Values(FusionKind::kMekf, FusionKind::kPaper),
                         [](const ::testing::TestParamInfo<FusionKind>& p) { return std::string(p.param == FusionKind::kMekf ? "mekf" : "paper"); });

}  // namespace
}  // namespace paonav::host

namespace paonav::host {
namespace {

// The scenario's IMU samples up to just after t (calibrated chip), then the
// frame rendered at t, through the pipeline.
Result<FrameResult> feedAndRender(const Scenario& sc, tracker::sim::SceneRenderer& renderer, Pipeline& p, TimeNs t,
                                  uint64_t k, TimeNs* tImu) {
  for (; *tImu <= t + 10 * kNsPerMs; *tImu += 10 * kNsPerMs) {
    const ImuReading r = sc.imuReading(*tImu);
    ImuMeasurement m;
    m.t = r.t;
    m.qRI = r.qRI;
    m.angularRateI = r.angularRateI;
    m.calibSys = m.calibGyro = m.calibAccel = 3;
    (void)p.addImu(m);
  }
  const auto rf = renderer.render(t, k);
  return p.addFrame({t, {rf.image.data, rf.image.cols, rf.image.rows, static_cast<int>(rf.image.step)}});
}

// A marker almost facing the camera from further away: plain IPPE (lowest
// reprojection error) picks the mirrored solution on some frames; the
// pipeline, with the IMU prediction, must never fuse a flipped pose. The
// corners are accurate to ~0.05 px, so it takes a frontal marker far away
// (~58 px at 0.6 m) for noise to tell the two solutions apart wrongly.
TEST(PipelineEndToEnd, NearFrontalMarkerFlipsPlainIppeButNeverTheFusedPose) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.motion.markerTiltDeg = 1.0;
  spec.motion.markerDistanceM = 0.60;
  spec.motion.reorientMinDeg = 1.0;
  spec.motion.reorientMaxDeg = 4.0;
  spec.motion.reorientations = 6;
  spec.occlusions.clear();
  const Scenario sc = Scenario::fromSpec(spec).value();
  auto renderer = tracker::sim::SceneRenderer::create(sc, 1280, 720).value();
  PipelineOptions po;
  po.intrinsics = renderer.intrinsics();
  po.markerSizeM = sc.spec().marker.sizeM;
  auto p = Pipeline::create(po).value();
  ASSERT_TRUE(p->setCalibration(sc.spec().qAI).ok());

  int plainFlips = 0, fusedFlips = 0, fused = 0, overruled = 0, frames = 0;
  TimeNs tImu = sc.findPhase("attach")->start - 200 * kNsPerMs;
  uint64_t k = 0;
  for (TimeNs t = sc.findPhase("attach")->start; t < sc.duration(); t += kNsPerSec / 15, ++k) {
    auto fr = feedAndRender(sc, renderer, *p, t, k, &tImu);
    ASSERT_TRUE(fr.ok());
    if (!fr->poseValid) continue;
    ++frames;
    const Quat truth = sc.truth(t).cameraMarker.q;
    auto plain = estimatePlanarPose(fr->corners, po.markerSizeM, po.intrinsics, std::nullopt);
    ASSERT_TRUE(plain.ok());
    // A flip: the pose is nearer the mirrored solution (the one further from
    // the truth) than the right one. (The chosen pose is refined, so it need
    // not equal either IPPE solution exactly.)
    const auto wrongChoice = [&](const PlanarPoseResult& r, const Quat& chosen) {
      if (r.count < 2) return false;
      const double d0 = angleBetween(r.solutions[0].cameraMarker.q, truth);
      const double d1 = angleBetween(r.solutions[1].cameraMarker.q, truth);
      const Quat& right = (d0 <= d1 ? r.solutions[0] : r.solutions[1]).cameraMarker.q;
      const Quat& mirrored = (d0 <= d1 ? r.solutions[1] : r.solutions[0]).cameraMarker.q;
      return angleBetween(chosen, mirrored) < angleBetween(chosen, right);
    };
    plainFlips += wrongChoice(*plain, plain->best().cameraMarker.q);
    overruled += fr->choseByImu;
    if (fr->fused) {
      ++fused;
      fusedFlips += wrongChoice(*plain, fr->cameraMarker.q);
    }
  }
  std::printf("near-frontal at 0.60 m: %d poses, plain IPPE flipped %d, IMU overruled %d, fused %d with %d flips\n",
              frames, plainFlips, overruled, fused, fusedFlips);
  EXPECT_GT(plainFlips, 0) << "the scenario must flip plain IPPE";
  EXPECT_EQ(fusedFlips, 0);
  EXPECT_GT(fused, frames / 2);
}

}  // namespace
}  // namespace paonav::host

namespace paonav::host {
namespace {

// Calibration through the pipeline at one camera noise and marker distance:
// what the collector with the stillness limit scaled to the measured jitter
// and one with the configured limit alone make of the same frames.
struct NoisyCalibration {
  CollectorProgress scaled, fixed;
  size_t scaledPairs = 0;
  Result<HandEyeResult> handEye = Error(ErrorCode::kInternal, "not run");
  double errorDeg = 0.0;
};

NoisyCalibration calibrateAtNoise(double pixelNoise, double distanceM) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.pixelNoiseSigma = pixelNoise;
  spec.motion.calibrationDistanceM = distanceM;
  const Scenario sc = Scenario::fromSpec(spec).value();
  auto renderer = tracker::sim::SceneRenderer::create(sc, 1280, 720).value();
  PipelineOptions po;
  po.intrinsics = renderer.intrinsics();
  po.markerSizeM = sc.spec().marker.sizeM;
  auto p = Pipeline::create(po).value();
  PairCollector scaled;
  PairCollectorOptions fixedOptions;
  fixedOptions.jitterFactor = 0.0;  // the limit as configured, whatever the jitter
  PairCollector fixed(fixedOptions);
  const TimeNs end = sc.findPhase("transfer-registration")->start;
  TimeNs tImu = 0;
  uint64_t k = 0;
  double reproj = 0.0;
  int poses = 0;
  for (TimeNs t = 0; t < end; t += kNsPerSec / 15, ++k) {
    auto fr = feedAndRender(sc, renderer, *p, t, k, &tImu);
    EXPECT_TRUE(fr.ok());
    if (!fr.ok() || !fr->poseValid) continue;
    reproj += fr->reprojectionErrorPx;
    ++poses;
    CalibrationObservation o;
    o.t = t;
    o.qCA = fr->cameraMarker.q;
    o.reprojectionErrorPx = fr->reprojectionErrorPx;
    o.ambiguous = fr->ambiguous;
    if (fr->imuAvailable) o.qRI = fr->qRIAtFrame;
    o.imuMotionDeg = p->imuMotionDeg(t, 0.5);
    EXPECT_TRUE(scaled.offer(o).ok());
    EXPECT_TRUE(fixed.offer(o).ok());
  }
  NoisyCalibration out;
  out.scaled = scaled.progress();
  out.fixed = fixed.progress();
  out.scaledPairs = scaled.pairs().size();
  out.handEye = calibrateHandEye(scaled.pairs());
  if (out.handEye.ok()) out.errorDeg = rad2deg(angleBetween(out.handEye->qAI, sc.spec().qAI));
  std::printf("pixel noise %.0f at %.2f m: %d poses, mean reprojection %.2f px, jitter %.3f deg/axis, still limit %.2f "
              "deg: %d pairs (fixed %.2f deg limit: %d pairs)",
              pixelNoise, distanceM, poses, reproj / std::max(poses, 1), out.scaled.markerJitterDeg,
              out.scaled.markerStillLimitDeg, out.scaled.pairs, out.fixed.markerStillLimitDeg, out.fixed.pairs);
  if (out.handEye.ok())
    std::printf("; X error %.3f deg, standard error %.3f deg (weakest axis %.3f), leave-one-out RMS %.3f deg, spread %.2f",
                out.errorDeg, out.handEye->standardErrorDeg, out.handEye->standardErrorMaxAxisDeg,
                out.handEye->leaveOneOutRmsDeg, out.handEye->axisSpread);
  std::printf("\n");
  return out;
}

// Issue 15: at pixel noise 8 (gray levels) calibration used to abort with 3
// pairs. It calibrates, and the jackknife standard error shown to the user
// is of the size of the actual error.
TEST(PipelineEndToEnd, CalibratesAtPixelNoise8AndTheStandardErrorCoversTheError) {
  const NoisyCalibration c = calibrateAtNoise(8.0, Scenario::builtIn().spec().motion.calibrationDistanceM);
  ASSERT_TRUE(c.handEye.ok()) << c.handEye.error().describe() << " (" << c.scaledPairs << " pairs)";
  EXPECT_GE(c.scaled.pairs, 8);
  EXPECT_LT(c.errorDeg, 1.0);
  EXPECT_GT(c.handEye->standardErrorDeg, 0.0);
  EXPECT_LT(c.errorDeg, 3.0 * c.handEye->standardErrorDeg) << "the error shown covers the actual one";
}

// Where the pose jitter exceeds what the configured stillness limit allows
// (pixel noise 8 with the calibration poses at 40 cm instead of 20: the
// tilt jitter grows with the distance; 0.14 deg per axis against 0.05), the fixed limit takes the held poses for motion and
// collects too few pairs to calibrate; the limit scaled to the measured
// jitter calibrates from the same frames.
TEST(PipelineEndToEnd, TheStillnessLimitScaledToTheJitterCalibratesWhereTheFixedOneCannot) {
  const NoisyCalibration c = calibrateAtNoise(8.0, 0.40);
  EXPECT_GT(c.scaled.markerStillLimitDeg, c.fixed.markerStillLimitDeg) << "the premise: jitter above the fixed limit";
  EXPECT_LT(c.fixed.pairs, 8) << "the premise: the fixed limit cannot calibrate here";
  ASSERT_TRUE(c.handEye.ok()) << c.handEye.error().describe() << " (" << c.scaledPairs << " pairs)";
  EXPECT_GE(c.scaled.pairs, 8);
  EXPECT_LT(c.errorDeg, 1.0);
  EXPECT_LT(c.errorDeg, 3.0 * c.handEye->standardErrorDeg) << "the error shown covers the actual one";
}

}  // namespace
}  // namespace paonav::host
