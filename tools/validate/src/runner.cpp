#include "paonav/validate/runner.h"

#include <chrono>
#include <deque>
#include <memory>

#include "paonav/common/noise.h"
#include "paonav/host/calibration/hand_eye.h"
#include "paonav/host/calibration/pair_collector.h"
#include "paonav/host/pipeline.h"
#include "paonav/host/registration/app_registration.h"
#include "paonav/host/tracking/tracking_reference.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace paonav::validate {
namespace {

// Host time = scenario time + this, so that every timestamp is positive.
constexpr TimeNs kHostOffset = kNsPerSec;

struct ModeRun {
  std::string name;
  bool usesImu = true;
  std::unique_ptr<host::Pipeline> pipeline;
  std::optional<host::TrackingReference> reference;
};

AnglePair radiographic(const AcetabularOrientation& o) { return o.radiographic; }

}  // namespace

Result<CaseResult> runCase(const Study& study, size_t caseIndex, const RunOptions& options) {
  if (caseIndex >= study.cases.size()) return Error(ErrorCode::kOutOfRange, "no such case");
  const StudyCase& sc = study.cases[caseIndex];
  PAONAV_ASSIGN_OR_RETURN(Scenario scenario, scenarioForCase(study, sc));
  auto rendererR = tracker::sim::SceneRenderer::create(scenario, options.width, options.height);
  if (!rendererR) return rendererR.error().wrap(sc.name);
  tracker::sim::SceneRenderer renderer = std::move(rendererR).value();

  std::vector<ModeRun> runs;
  for (const std::string& m : study.modes) {
    host::PipelineOptions po;
    po.intrinsics = renderer.intrinsics();
    po.dictionary = scenario.spec().marker.dictionary;
    po.markerId = scenario.spec().marker.id;
    po.markerSizeM = scenario.spec().marker.sizeM;
    PAONAV_ASSIGN_OR_RETURN(po.fusion, host::parseFusionKind(m));
    PAONAV_ASSIGN_OR_RETURN(auto p, host::Pipeline::create(po));
    runs.push_back({m, po.fusion != host::FusionKind::kMarkerOnly, std::move(p), std::nullopt});
  }
  host::Pipeline& lead = *runs.front().pipeline;  // detection and IMU are the same in every mode

  CaseResult out;
  out.caseName = sc.name;
  const ScenarioSpec& spec = scenario.spec();
  const Phase* regPhase = scenario.findPhase("registration");
  const Phase* attach = scenario.findPhase("attach");
  if (!regPhase || !attach) return Error(ErrorCode::kInternal, "scenario lacks registration/attach phases");
  const auto calibHolds = scenario.phasesOfKind(PhaseKind::kCalibrationHold);
  const TimeNs calibEnd = calibHolds.empty() ? 0 : calibHolds.back()->end;
  const TimeNs t0 = scenario.trackingStart();
  std::vector<const Phase*> holds = scenario.phasesOfKind(PhaseKind::kReorientHold);
  size_t nextHold = 0;

  host::PairCollector collector;
  std::optional<Quat> qAI;
  std::optional<Quat> qRP;
  bool tracking = false;
  std::deque<host::ImuMeasurement> recentImu;

  const TimeNs imuPeriod = secToNs(1.0 / spec.imu.rateHz);
  const TimeNs framePeriod = secToNs(1.0 / options.fps);
  TimeNs nextImu = 0, nextFrame = 0;
  uint64_t frameIndex = 0;
  const auto wallStart = std::chrono::steady_clock::now();
  const TimeNs end = scenario.duration();
  double lastProgress = -1.0;

  while (nextImu <= end || nextFrame <= end) {
    const bool imuFirst = nextImu <= nextFrame;
    const TimeNs t = imuFirst ? nextImu : nextFrame;
    if (options.progress && nsToSec(t) / nsToSec(end) - lastProgress > 0.02) {
      lastProgress = nsToSec(t) / nsToSec(end);
      options.progress(lastProgress);
    }
    if (imuFirst) {
      const ImuReading r = scenario.imuReading(t);
      host::ImuMeasurement m;
      m.t = r.t + kHostOffset;
      m.qRI = r.qRI;
      m.angularRateI = r.angularRateI;
      m.calibSys = m.calibGyro = m.calibAccel = 3;
      for (ModeRun& run : runs) PAONAV_TRY(run.pipeline->addImu(m));
      recentImu.push_back(m);
      while (recentImu.size() > 400) recentImu.pop_front();
      nextImu += imuPeriod;
    } else {
      tracker::sim::RenderedFrame f = renderer.render(t, frameIndex++);
      host::FrameInput in;
      in.t = t + kHostOffset;
      in.image = {f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])};
      std::optional<host::FrameResult> leadResult;
      for (ModeRun& run : runs) {
        auto fr = run.pipeline->addFrame(in);
        if (!fr) return fr.error().wrap(sc.name + " frame " + std::to_string(frameIndex));
        if (!leadResult) leadResult = *fr;
      }
      // Calibration: offer every frame of the calibration phase to the collector.
      if (t < calibEnd && leadResult->poseValid) {
        host::CalibrationObservation obs;
        obs.t = in.t;
        obs.qCA = leadResult->cameraMarker.q;
        obs.reprojectionErrorPx = leadResult->reprojectionErrorPx;
        obs.ambiguous = leadResult->ambiguous;
        if (leadResult->imuAvailable) obs.qRI = leadResult->qRIAtFrame;
        obs.imuMotionDeg = lead.imuMotionDeg(in.t, 0.5);
        (void)collector.offer(obs);  // a refusal is a decision, not an error
      }
      nextFrame += framePeriod;
    }

    // Workflow steps, at the times an operator would take them.
    if (!qAI && t >= calibEnd) {
      auto hec = host::calibrateHandEye(collector.pairs());
      if (!hec) return hec.error().wrap(sc.name + ": calibration");
      qAI = hec->qAI;
      out.calibrationPairs = hec->pairs;
      out.calibrationResidualDeg = hec->residualRmsDeg;
      out.calibrationErrorDeg = rad2deg(angleBetween(*qAI, spec.qAI));
      for (ModeRun& run : runs) PAONAV_TRY(run.pipeline->setCalibration(*qAI));
    }
    if (qAI && !qRP && t >= regPhase->end - secToNs(0.2)) {
      std::vector<host::ImuMeasurement> window;
      for (const auto& m : recentImu)
        if (m.t >= regPhase->end - secToNs(1.7) + kHostOffset) window.push_back(m);
      auto reg = host::registerApp(window, qAI);
      if (!reg) return reg.error().wrap(sc.name + ": registration");
      qRP = reg->qRP;
      // Truth: R_R_P = R_R_W R_W_P at the registration time.
      const GroundTruth g = scenario.truth(regPhase->end - secToNs(1.0));
      out.registrationErrorDeg = rad2deg(angleBetween(*qRP, g.qRW * spec.qWP));
    }
    if (qRP && !tracking && t >= t0) {
      for (ModeRun& run : runs) {
        const host::NavEstimate est = run.pipeline->estimate(t0 + kHostOffset);
        const auto qRIt0 = run.pipeline->imuAt(t0 + kHostOffset);
        if (!est.valid || !qRIt0)
          return Error(ErrorCode::kPrecondition, sc.name + " (" + run.name + "): no estimate at t0 — marker not found during attach");
        host::HipPlan plan{spec.plan.side, spec.plan.nativeRadiographic};
        PAONAV_ASSIGN_OR_RETURN(auto ref, host::TrackingReference::create(*qRP, *qRIt0, *qAI, est.qCA, plan));
        run.reference = ref;
      }
      tracking = true;
    }
    // Measure near the end of each hold, when the surgeon would read the display.
    if (tracking && nextHold < holds.size() && t >= holds[nextHold]->end - secToNs(0.3)) {
      const Phase* hold = holds[nextHold++];
      const TimeNs tm = hold->end - secToNs(0.3);
      const AnglePair truth = radiographic(scenario.acetabularOrientation(tm));
      AnglePair reference = truth;
      const double refSigma = study.noise.referenceNoiseDeg;
      reference.inclinationDeg += refSigma * gaussian(sc.seed, kStreamScenarioMotion + 9, 2 * hold->index);
      reference.anteversionDeg += refSigma * gaussian(sc.seed, kStreamScenarioMotion + 9, 2 * hold->index + 1);
      for (ModeRun& run : runs) {
        Measurement m;
        m.caseName = sc.name;
        m.caseIndex = static_cast<int>(caseIndex);
        m.reorientation = hold->index;
        m.mode = run.name;
        m.truth = truth;
        m.reference = reference;
        const host::NavEstimate est = run.pipeline->estimate(tm + kHostOffset);
        m.optical = est.optical;
        // Without an IMU nothing carries the estimate through an occlusion:
        // a marker-only system has no current value to show, so none is counted.
        m.valid = est.valid && (run.usesImu || est.optical);
        if (m.valid) {
          auto ang = run.reference->angles(est.qCA);
          if (ang) m.measured = ang->radiographic;
          m.valid = m.valid && ang.ok();
        }
        out.measurements.push_back(m);
      }
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
  out.framesPerSecond = wall > 0 ? static_cast<double>(frameIndex) / wall : 0.0;
  if (options.progress) options.progress(1.0);
  return out;
}

}  // namespace paonav::validate
