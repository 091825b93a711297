#include "paonav/validate/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>

#include "paonav/common/noise.h"
#include "paonav/host/calibration/hand_eye.h"
#include "paonav/host/calibration/pair_collector.h"
#include "paonav/host/pipeline.h"
#include "paonav/host/registration/app_registration.h"
#include "paonav/host/tracking/tracking_reference.h"
#include "paonav/tracker/encoder.h"
#include "paonav/tracker/sim/scene_renderer.h"
#include "paonav/validate/imu_source.h"
#include "paonav/validate/imu_source.h"

namespace paonav::validate {
namespace {

// Host time = scenario time + this, so that every timestamp is positive.
constexpr TimeNs kHostOffset = kNsPerSec;

struct ModeRun {
  std::string name;
  ModeSpec spec;
  bool usesImu = true;
  std::unique_ptr<host::Pipeline> pipeline;
  std::optional<host::TrackingReference> reference;
  std::optional<host::NavEstimate> atLastFrame;  // the estimate right after the last frame's update
};

AnglePair radiographic(const AcetabularOrientation& o) { return o.radiographic; }

}  // namespace

AnglePair referenceAngles(const Scenario& sc, const CaseErrors& errors, double noiseDeg, TimeNs t0, TimeNs tm,
                          uint64_t seed, uint64_t index) {
  const Quat dP = sc.truth(tm).pelvisMarker.q * sc.truth(t0).pelvisMarker.q.conjugate();  // Delta R_P
  const Quat& e = errors.qReferenceRegistration;                                          // R_P_P'
  // Both ends of its Delta R are measured: the bodies' error now and the one
  // it had at the t0 capture.
  const Quat body = expQuat(gaussian3(seed, kStreamScenarioMotion + 9, index) * deg2rad(noiseDeg));
  const Quat dRef = body * e.conjugate() * dP * e * errors.qReferenceBodyAtT0.conjugate();
  // The reference's native axis is the true one; the host's plan may differ
  // (CaseErrors::hostNative).
  const Vec3 n0 = axisFromRadiographic(sc.spec().plan.side, sc.spec().plan.nativeRadiographic);
  auto o = orientationFromAxis(sc.spec().plan.side, dRef * n0);
  return o ? o->radiographic : AnglePair{std::nan(""), std::nan("")};
}

host::FusionOptions fusionOptionsForMode(const ModeSpec& mode) {
  host::FusionOptions f;
  f.kind = host::parseFusionKind(mode.kind).value();
  if (mode.markerSigmaDeg) f.markerSigmaDeg = *mode.markerSigmaDeg;
  if (mode.paperProcessNoisePerS) f.paperProcessNoisePerS = *mode.paperProcessNoisePerS;
  if (f.kind == host::FusionKind::kPaper) {
    // The paper's filter as printed (eqs. 16-22): every detected marker is an
    // update, and R_C_R stays the one of its first fix. No innovation gate,
    // so no run of rejections that would re-initialise (and re-align) it.
    f.gateChi2 = std::numeric_limits<double>::infinity();
    f.reinitAfterRejections = std::numeric_limits<int>::max();
    f.initAgreeingFixes = 1;
  }
  return f;
}

Result<CaseResult> runCase(const Study& study, size_t caseIndex, const RunOptions& options) {
  if (caseIndex >= study.cases.size()) return Error(ErrorCode::kOutOfRange, "no such case");
  const StudyCase& sc = study.cases[caseIndex];
  PAONAV_ASSIGN_OR_RETURN(Scenario scenario, scenarioForCase(study, sc));
  auto rendererR = tracker::sim::SceneRenderer::create(scenario, options.width, options.height);
  if (!rendererR) return rendererR.error().wrap(sc.name);
  tracker::sim::SceneRenderer renderer = std::move(rendererR).value();

  // The host is told the calibrated camera, not the renderer's exact one.
  const CaseErrors errors = drawCaseErrors(study, sc, scenario.spec().camera.intrinsics);
  std::vector<ModeRun> runs;
  for (const std::string& m : study.modes) {
    PAONAV_ASSIGN_OR_RETURN(ModeSpec ms, parseModeSpec(m));
    host::PipelineOptions po;
    po.intrinsics = errors.hostIntrinsics.scaled(options.width, options.height);
    po.dictionary = scenario.spec().marker.dictionary;
    po.markerId = scenario.spec().marker.id;
    po.markerSizeM = scenario.spec().marker.sizeM;
    PAONAV_ASSIGN_OR_RETURN(po.fusion, host::parseFusionKind(ms.kind));
    po.fusionTuning = fusionOptionsForMode(ms);
    po.gateChi2 = po.fusionTuning.gateChi2;  // the pipeline's field overrides the tuning's
    PAONAV_ASSIGN_OR_RETURN(auto p, host::Pipeline::create(po));
    const bool usesImu = po.fusion != host::FusionKind::kMarkerOnly;
    runs.push_back({m, ms, usesImu, std::move(p), std::nullopt, std::nullopt});
  }
  // Detection is the same in every mode; calibration pairs need the raw IMU
  // stream, so the lead is a mode that gets it.
  auto leadIt = std::find_if(runs.begin(), runs.end(), [](const ModeRun& r) { return !r.spec.pelvisImu; });
  if (leadIt == runs.end()) return Error(ErrorCode::kInvalidArgument, "a study with pelvis-imu modes needs one mode without it");
  host::Pipeline& lead = *leadIt->pipeline;
  const std::string leadName = leadIt->name;
  PAONAV_ASSIGN_OR_RETURN(auto imuSource, ImuSource::create(scenario, study.noise.bno055Registers));
  const PelvisImu pelvisImu(scenario, errors.pelvisImu);
  std::optional<tracker::JpegEncoder> jpeg;
  if (study.noise.jpegQuality > 0) {
    PAONAV_ASSIGN_OR_RETURN(auto enc, tracker::JpegEncoder::create());
    jpeg.emplace(std::move(enc));
  }
  std::string jpegBytes, decoded;
  const Phase* wait = scenario.findPhase("wait-before-t0");
  // Pelvis-IMU modes: R_R'_R, found once the marker is seen with calibration.
  std::optional<Quat> pelvisToMarkerRef;
  std::optional<std::pair<TimeNs, host::FrameResult>> lastLeadPose;
  int attachFrames = 0, attachFound = 0, attachPoses = 0, attachFused = 0;
  std::string attachLastGate;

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
      if (auto r = imuSource->sample(t)) {
        host::ImuMeasurement m;
        m.t = r->t + kHostOffset + errors.clockOffsetErrorNs;
        m.qRI = r->qRI;
        m.angularRateI = r->angularRateI;
        m.calibSys = r->calibSys;
        m.calibGyro = r->calibGyro;
        m.calibAccel = r->calibAccel;
        for (ModeRun& run : runs) {
          host::ImuMeasurement mi = m;
          // The camera-frame IMU: R_C_I = R_C_R' R_R'_R R_R_I.
          if (run.spec.pelvisImu && pelvisToMarkerRef)
            mi.qRI = (pelvisImu.reading(r->t, static_cast<uint64_t>(nextImu / imuPeriod)).conjugate() *
                      *pelvisToMarkerRef * r->qRI).normalized();
          PAONAV_TRY(run.pipeline->addImu(mi));
        }
        recentImu.push_back(m);
        while (recentImu.size() > 400) recentImu.pop_front();
      }
      nextImu += imuPeriod;
    } else {
      if (wait && t >= wait->start && t < wait->end) {
        // Minutes with the marker away: nothing to see, so nothing rendered.
        nextFrame += framePeriod;
        continue;
      }
      tracker::sim::RenderedFrame f = renderer.render(t, frameIndex++);
      host::FrameInput in;
      in.t = t + kHostOffset;
      in.image = {f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])};
      if (jpeg) {
        // The product's stream: the tracker encodes, the host decodes.
        PAONAV_TRY(jpeg->encode({f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])},
                                study.noise.jpegQuality, &jpegBytes));
        int w = 0, h = 0;
        PAONAV_TRY(tracker::decodeJpegGray(jpegBytes, &decoded, &w, &h));
        in.image = {reinterpret_cast<const uint8_t*>(decoded.data()), w, h, w};
      }
      std::optional<host::FrameResult> leadResult;
      for (ModeRun& run : runs) {
        auto fr = run.pipeline->addFrame(in);
        if (!fr) return fr.error().wrap(sc.name + " frame " + std::to_string(frameIndex));
        if (run.pipeline.get() == &lead) leadResult = *fr;
        // After the update, or the prediction when the marker was not used
        // (the paper: "the final orientation output is the one after the
        // prediction step").
        run.atLastFrame = run.pipeline->estimate(in.t);
      }
      if (leadResult->poseValid && leadResult->imuAvailable) lastLeadPose = {in.t, *leadResult};
      if (t >= attach->start && t < t0) {
        // What attach saw, for the error when t0 finds no estimate.
        ++attachFrames;
        attachFound += leadResult->found;
        attachPoses += leadResult->poseValid;
        attachFused += leadResult->fused;
        if (!leadResult->gateReason.empty()) attachLastGate = leadResult->gateReason;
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
      if (lastLeadPose) {
        // R_R'_R = R_R'_C R_C_A R_A_I R_R_I^T at the last calibration pose;
        // from here the pelvis-IMU modes get camera-frame samples (a new
        // IMU epoch for them).
        const host::FrameResult& fr = lastLeadPose->second;
        const TimeNs ts = lastLeadPose->first - kHostOffset;
        pelvisToMarkerRef = (pelvisImu.reading(ts, 0) * fr.cameraMarker.q * *qAI * fr.qRIAtFrame.conjugate()).normalized();
        for (ModeRun& run : runs)
          if (run.spec.pelvisImu) run.pipeline->restartImuEpoch();
      } else if (std::any_of(runs.begin(), runs.end(), [](const ModeRun& r) { return r.spec.pelvisImu; })) {
        return Error(ErrorCode::kPrecondition, sc.name + ": no marker pose with IMU during calibration for the pelvis IMU");
      }
    }
    if (qAI && !qRP && t >= regPhase->end - secToNs(0.2)) {
      std::vector<host::ImuMeasurement> window;
      for (const auto& m : recentImu)
        if (m.t >= regPhase->end - secToNs(1.7) + kHostOffset) window.push_back(m);
      auto reg = host::registerApp(window, qAI);
      if (!reg) return reg.error().wrap(sc.name + ": registration");
      qRP = reg->qRP;
      // Truth: R_R_P = R_R_W R_W_P at the registration time (in the
      // source's reference: the chip re-zeroes its heading).
      const TimeNs tr = regPhase->end - secToNs(1.0);
      const GroundTruth g = scenario.truth(tr);
      out.registrationErrorDeg = rad2deg(angleBetween(*qRP, imuSource->referenceFix() * g.qRW * scenario.pelvisInWorld(tr)));
    }
    if (qRP && !tracking && t >= t0) {
      for (ModeRun& run : runs) {
        const host::NavEstimate est = run.pipeline->estimate(t0 + kHostOffset);
        // R_R_I(t0) in the marker IMU's own reference, as registered: from
        // the lead, which gets the raw stream in every study.
        const auto qRIt0 = lead.imuAt(t0 + kHostOffset);
        if (!qRIt0) return Error(ErrorCode::kPrecondition, sc.name + ": no IMU sample around t0");
        if (!est.valid)
          return Error(ErrorCode::kPrecondition,
                       sc.name + " (" + run.name + "): no estimate at t0 — during attach " + std::to_string(attachFrames) +
                           " frames, marker found in " + std::to_string(attachFound) + ", pose in " +
                           std::to_string(attachPoses) + ", fused (" + leadName + ") in " +
                           std::to_string(attachFused) + (attachLastGate.empty() ? "" : "; last refusal: " + attachLastGate));
        // The host's plan: its own native angles, not the reference's.
        host::HipPlan plan{spec.plan.side, errors.hostNative};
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
      const AnglePair reference = referenceAngles(scenario, errors, study.noise.referenceNoiseDeg, t0, tm, sc.seed,
                                                  static_cast<uint64_t>(hold->index));
      for (ModeRun& run : runs) {
        Measurement m;
        m.caseName = sc.name;
        m.caseIndex = static_cast<int>(caseIndex);
        m.reorientation = hold->index;
        m.mode = run.name;
        m.truth = truth;
        m.reference = reference;
        // At the display time, or at the last frame instant (after its update).
        const host::NavEstimate est = run.spec.readAtFrame && run.atLastFrame ? *run.atLastFrame
                                                                              : run.pipeline->estimate(tm + kHostOffset);
        m.optical = est.optical;
        m.filterErrorDeg = rad2deg(angleBetween(est.qCA, scenario.truth(tm).cameraMarker.q));
        m.filterSigmaDeg = est.sigmaDeg;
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
