#include "paonav/common/scenario.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "paonav/common/noise.h"

namespace paonav {
namespace {

constexpr double kGravity = 9.80665;

// Minimum-jerk profile: zero velocity and acceleration at both ends.
double minimumJerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

Vec3 unitVector(uint64_t seed, uint64_t index) {
  Vec3 v = gaussian3(seed, kStreamScenarioMotion, index);
  if (v.norm() < 1e-9) v = Vec3::UnitX();
  return v.normalized();
}

double uniformIn(uint64_t seed, uint64_t index, double lo, double hi) {
  return lo + (hi - lo) * uniform01(seed, kStreamScenarioMotion + 1, index);
}

// Is the marker fully in the image and facing the camera enough to be tracked?
bool trackable(const CameraIntrinsics& cam, const Pose& camMarker, double sizeM, double maxViewDeg) {
  for (const Vec3& c : markerCorners(sizeM)) {
    auto px = cam.project(camMarker.apply(c));
    if (!px || !cam.inImage(*px, 0.06 * cam.width)) return false;
  }
  const Vec3 normalC = camMarker.q * Vec3::UnitZ();
  const Vec3 toCamera = -camMarker.t.normalized();
  return rad2deg(std::acos(std::clamp(normalC.dot(toCamera), -1.0, 1.0))) <= maxViewDeg;
}

}  // namespace

const char* phaseKindName(PhaseKind kind) {
  switch (kind) {
    case PhaseKind::kIdle: return "idle";
    case PhaseKind::kCalibrationMove: return "calibration-move";
    case PhaseKind::kCalibrationHold: return "calibration-hold";
    case PhaseKind::kTransfer: return "transfer";
    case PhaseKind::kRegistration: return "registration";
    case PhaseKind::kAttach: return "attach";
    case PhaseKind::kReorientMove: return "reorient-move";
    case PhaseKind::kReorientHold: return "reorient-hold";
  }
  return "?";
}

const char* faultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::kImuNackBurst: return "imu_nack_burst";
    case FaultKind::kImuCorruptBytes: return "imu_corrupt_bytes";
    case FaultKind::kImuSelfReset: return "imu_self_reset";
    case FaultKind::kImuFrozenOutput: return "imu_frozen_output";
    case FaultKind::kCameraBlackout: return "camera_blackout";
    case FaultKind::kImuDrift: return "imu_drift";
    case FaultKind::kImuTimestampGlitch: return "imu_timestamp_glitch";
    case FaultKind::kCameraTimestampGlitch: return "camera_timestamp_glitch";
  }
  return "?";
}

Result<FaultKind> parseFaultKind(const std::string& s) {
  for (FaultKind k : {FaultKind::kImuNackBurst, FaultKind::kImuCorruptBytes, FaultKind::kImuSelfReset,
                      FaultKind::kImuFrozenOutput, FaultKind::kCameraBlackout, FaultKind::kImuDrift,
                      FaultKind::kImuTimestampGlitch, FaultKind::kCameraTimestampGlitch})
    if (s == faultKindName(k)) return k;
  return Error(ErrorCode::kInvalidArgument, "unknown fault kind \"" + s + "\"");
}


Scenario Scenario::builtIn() {
  ScenarioSpec s;
  s.name = "default";
  s.seed = 20161001;
  // IMU behind the marker, upside down and turned 90 degrees, with the few
  // degrees of mounting error that calibration exists to find.
  s.qAI = Quat(rotX(kPi) * rotZ(kPi / 2) * expSO3(Vec3(deg2rad(1.2), deg2rad(-0.8), deg2rad(1.5))));
  // Supine patient: APP normal (z_P, anterior) close to up, table turned 20 degrees.
  s.qWP = Quat(rotZ(deg2rad(20.0)) * rotX(deg2rad(3.0)));
  // Camera on the iliac crest looking distally-laterally at the fragment.
  s.camInPelvis = {Quat(rotZ(deg2rad(-15.0)) * rotX(deg2rad(115.0))), Vec3(-0.08, 0.12, 0.05)};
  // A small wide-ish camera module: mild barrel distortion, as a calibration
  // of a Raspberry Pi camera at 1280x720 typically reports.
  s.camera.intrinsics.dist = {-0.08, 0.12, 0.0005, -0.0003, 0.0};
  s.occlusions = {};
  Scenario sc;
  sc.spec_ = std::move(s);
  sc.generate();
  // The default shows the IMU carrying on: the marker is hidden during
  // reorientation 8 (move and hold) and half covered during reorientation 14.
  if (const Phase* m = sc.findPhase("reorient-move-8"); m) {
    const Phase* h = sc.findPhase("reorient-8");
    sc.spec_.occlusions.push_back({m->start, h ? h->end : m->end, 1.0});
  }
  if (const Phase* h = sc.findPhase("reorient-14"); h) sc.spec_.occlusions.push_back({h->start, h->end, 0.4});
  return sc;
}

Result<Scenario> Scenario::fromSpec(ScenarioSpec spec) {
  if (spec.motion.calibrationPoses < 0 || spec.motion.reorientations < 0)
    return Error(ErrorCode::kInvalidArgument, "pose counts must not be negative");
  Scenario sc;
  sc.spec_ = std::move(spec);
  sc.generate();
  return sc;
}

void Scenario::generate() {
  const MotionSpec& m = spec_.motion;
  const CameraIntrinsics& cam = spec_.camera.intrinsics;
  const Pose pelvisCamera = spec_.camInPelvis;  // T_P_C
  const uint64_t seed = spec_.seed;
  phases_.clear();
  keys_.clear();

  TimeNs t = 0;
  auto addPhase = [&](std::string name, PhaseKind kind, double seconds, int index) {
    Phase p{std::move(name), kind, t, t + secToNs(seconds), index};
    t = p.end;
    phases_.push_back(p);
  };
  auto inPelvis = [&](const Pose& camMarker) { return pelvisCamera * camMarker; };
  Quat qWP = spec_.qWP;  // changes with each pelvis motion
  auto addKey = [&](TimeNs at, const Pose& pelvisMarker) { keys_.push_back({at, pelvisMarker, qWP}); };

  // Calibration: the hand-held marker in front of the camera, facing it.
  const Quat facing(rotX(kPi));
  const Pose calibBase{facing, Vec3(0.0, 0.0, m.calibrationDistanceM)};
  addKey(0, inPelvis(calibBase));
  addPhase("idle", PhaseKind::kIdle, m.idleS, 0);
  addKey(t, inPelvis(calibBase));
  std::vector<Quat> calibrationPoses;
  for (int j = 1; j <= m.calibrationPoses; ++j) {
    // Axes cycle through the marker's x, y and z with random perturbation so
    // that the motion axes span all three dimensions (calibration needs it).
    Pose pose;
    for (uint64_t attempt = 0;; ++attempt) {
      const uint64_t k = static_cast<uint64_t>(j) * 64 + attempt;
      Vec3 axis = Vec3::Unit((j - 1) % 3) + 0.5 * unitVector(seed, 1000 + k);
      axis.normalize();
      const double angle = deg2rad(m.calibrationTiltDeg * uniformIn(seed, 2000 + k, 0.6, 1.3)) *
                           (uniform01(seed, kStreamScenarioMotion + 2, k) < 0.5 ? -1.0 : 1.0);
      const Vec3 offset(uniformIn(seed, 3000 + k, -0.02, 0.02), uniformIn(seed, 4000 + k, -0.015, 0.015),
                        m.calibrationDistanceM + uniformIn(seed, 5000 + k, -0.02, 0.02));
      pose = {facing * expQuat(axis * angle), offset};
      // Each pose must differ clearly from every earlier one (and from the
      // base), or a calibration collector would rightly refuse it as a repeat.
      bool separated = angleBetween(pose.q, calibBase.q) >= deg2rad(15.0);
      for (const Quat& q : calibrationPoses)
        separated = separated && angleBetween(pose.q, q) >= deg2rad(15.0);
      if ((separated && trackable(cam, pose, spec_.marker.sizeM, 55.0)) || attempt > 200) break;
    }
    calibrationPoses.push_back(pose.q);
    addPhase("calibration-move-" + std::to_string(j), PhaseKind::kCalibrationMove, m.calibrationMoveS, j);
    addKey(t, inPelvis(pose));
    addPhase("calibration-" + std::to_string(j), PhaseKind::kCalibrationHold, m.calibrationHoldS, j);
    addKey(t, inPelvis(pose));
  }

  // Registration device: marker axes = APP axes (R_P_A = I), out of view.
  const Pose regPose{spec_.qRegistrationError, Vec3(0.0, 0.25, 0.10)};
  addPhase("transfer-registration", PhaseKind::kTransfer, m.transferS, 0);
  addKey(t, regPose);
  addPhase("registration", PhaseKind::kRegistration, m.registrationS, 0);
  addKey(t, regPose);
  if (m.waitBeforeT0S > 0) {
    // Put down still, out of view, until the fragment is free.
    const Pose put{regPose.q, regPose.t + Vec3(0.0, 0.05, 0.0)};
    addPhase("wait-before-t0", PhaseKind::kTransfer, m.waitBeforeT0S, 0);
    addKey(t - secToNs(m.waitBeforeT0S) + std::min<TimeNs>(secToNs(1.0), secToNs(m.waitBeforeT0S) / 2), put);
    addKey(t, put);
  }

  // Marker on the fragment, tilted from frontal about an in-plane axis.
  const Vec3 tiltAxis = Vec3(1.0, 0.5, 0.0).normalized();
  const Pose camMarker0{facing * expQuat(tiltAxis * deg2rad(m.markerTiltDeg)), Vec3(0.01, -0.005, m.markerDistanceM)};
  const Pose native = inPelvis(camMarker0);
  addPhase("transfer-fragment", PhaseKind::kTransfer, m.transferS, 0);
  addKey(t, native);
  addPhase("attach", PhaseKind::kAttach, m.attachS, 0);
  addKey(t, native);

  // Reorientations about the acetabular centre, each from the native pose.
  const Vec3 pivotP = native.apply(Vec3(0.0, -0.01, -m.pivotOffsetM));
  for (int k = 1; k <= m.reorientations; ++k) {
    Pose pose;
    for (uint64_t attempt = 0;; ++attempt) {
      const uint64_t key = 100000 + static_cast<uint64_t>(k) * 64 + attempt;
      const double angle = deg2rad(uniformIn(seed, key, m.reorientMinDeg, m.reorientMaxDeg));
      const Quat dR = expQuat(unitVector(seed, key) * angle);
      pose = {(dR * native.q).normalized(), pivotP + dR * (native.t - pivotP)};
      if (trackable(cam, pelvisCamera.inverse() * pose, spec_.marker.sizeM, 60.0) || attempt > 50) break;
    }
    if (m.pelvisMotionDeg > 0) {
      const Vec3 turn = gaussian3(seed, kStreamScenarioMotion + 3, static_cast<uint64_t>(k)) * deg2rad(m.pelvisMotionDeg);
      qWP = (qWP * expQuat(turn)).normalized();
    }
    addPhase("reorient-move-" + std::to_string(k), PhaseKind::kReorientMove, m.reorientMoveS, k);
    addKey(t, pose);
    addPhase("reorient-" + std::to_string(k), PhaseKind::kReorientHold, m.reorientHoldS, k);
    addKey(t, pose);
  }
  addPhase("end", PhaseKind::kIdle, m.endS, 0);
  addKey(t, keys_.back().pelvisMarker);
  duration_ = t;

  // Heading the gyro integrates: the world-vertical component of the
  // angular rate, summed on the IMU's sample grid (midpoint rule).
  const TimeNs period = std::max<TimeNs>(1, std::llround(1e9 / std::max(1.0, spec_.imu.rateHz)));
  verticalStart_ = -secToNs(1.0);
  verticalRotation_.assign(1, 0.0);
  slowVerticalRotation_.assign(1, 0.0);
  const double threshold = deg2rad(spec_.imu.slowRotationThresholdDps) * nsToSec(period);  // per period
  auto qWIAt = [&](TimeNs at) {
    const auto [pm, wp] = keyAt(at);
    return Quat((wp * pm.q * spec_.qAI).normalized());
  };
  Quat prev = qWIAt(verticalStart_);
  for (TimeNs at = verticalStart_ + period; at <= duration_ + secToNs(2.0); at += period) {
    const Quat next = qWIAt(at);
    const Vec3 dW = prev * logQuat(prev.conjugate() * alignSign(next, prev));  // rotation vector in W
    verticalRotation_.push_back(verticalRotation_.back() + dW.z());
    slowVerticalRotation_.push_back(slowVerticalRotation_.back() + (dW.norm() < threshold ? dW.z() : 0.0));
    prev = next;
  }
}

double Scenario::sampled(const std::vector<double>& v, TimeNs t) const {
  if (v.size() < 2) return 0.0;
  const TimeNs period = std::max<TimeNs>(1, std::llround(1e9 / std::max(1.0, spec_.imu.rateHz)));
  const double x = static_cast<double>(t - verticalStart_) / static_cast<double>(period);
  if (x <= 0) return v.front();
  const size_t i = static_cast<size_t>(x);
  if (i + 1 >= v.size()) return v.back();
  const double f = x - static_cast<double>(i);
  const double atZero = v[static_cast<size_t>(-verticalStart_ / period)];
  return v[i] * (1 - f) + v[i + 1] * f - atZero;
}

std::pair<Pose, Quat> Scenario::keyAt(TimeNs t) const {
  if (t <= keys_.front().t) return {keys_.front().pelvisMarker, keys_.front().qWP};
  if (t >= keys_.back().t) return {keys_.back().pelvisMarker, keys_.back().qWP};
  auto it = std::upper_bound(keys_.begin(), keys_.end(), t, [](TimeNs v, const Key& k) { return v < k.t; });
  const Key& b = *it;
  const Key& a = *(it - 1);
  const double tau = b.t == a.t ? 1.0 : static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  const double s = minimumJerk(tau);
  return {interpolate(a.pelvisMarker, b.pelvisMarker, s), a.qWP.slerp(s, alignSign(b.qWP, a.qWP)).normalized()};
}

Quat Scenario::pelvisInWorld(TimeNs t) const { return keyAt(t).second; }

const Phase* Scenario::phaseAt(TimeNs t) const {
  if (phases_.empty()) return nullptr;
  if (t < 0) return &phases_.front();
  for (const Phase& p : phases_)
    if (t >= p.start && t < p.end) return &p;
  return &phases_.back();
}

const Phase* Scenario::findPhase(std::string_view name) const {
  for (const Phase& p : phases_)
    if (p.name == name) return &p;
  return nullptr;
}

std::vector<const Phase*> Scenario::phasesOfKind(PhaseKind kind) const {
  std::vector<const Phase*> out;
  for (const Phase& p : phases_)
    if (p.kind == kind) out.push_back(&p);
  return out;
}

TimeNs Scenario::trackingStart() const {
  const Phase* a = findPhase("attach");
  return a ? a->mid() : 0;
}

double Scenario::occludedFraction(TimeNs t) const {
  const Phase* p = phaseAt(t);
  if (p && (p->kind == PhaseKind::kTransfer || p->kind == PhaseKind::kRegistration)) return 1.0;
  double f = 0.0;
  for (const Occlusion& o : spec_.occlusions)
    if (t >= o.start && t < o.end) f = std::max(f, o.fraction);
  return f;
}

GroundTruth Scenario::truth(TimeNs t) const {
  GroundTruth g;
  g.t = t;
  Quat qWP;
  std::tie(g.pelvisMarker, qWP) = keyAt(t);
  g.cameraMarker = spec_.camInPelvis.inverse() * g.pelvisMarker;
  g.qWI = (qWP * g.pelvisMarker.q * spec_.qAI).normalized();
  const double yaw = deg2rad(spec_.imu.yawOffsetDeg + spec_.imu.yawDriftDegPerMin * nsToSec(t) / 60.0);
  g.qRW = Quat(rotZ(-yaw));
  g.qRI = (g.qRW * g.qWI).normalized();
  // Angular rate from a central difference of R_W_I, expressed in I.
  constexpr TimeNs kDt = 1'000'000;
  auto qWIAt = [&](TimeNs at) {
    const auto [pm, wp] = keyAt(at);
    return Quat((wp * pm.q * spec_.qAI).normalized());
  };
  const Quat a = qWIAt(t - kDt);
  const Quat b = qWIAt(t + kDt);
  g.angularRateI = logQuat(a.conjugate() * alignSign(b, a)) / nsToSec(2 * kDt);
  g.gravityI = g.qWI.conjugate() * Vec3(0, 0, kGravity);
  // Linear acceleration: second central difference of the marker's position
  // in W (5 ms step: smooth over the trajectory, exact for its polynomials).
  constexpr TimeNs kDa = 5'000'000;
  auto posW = [&](TimeNs at) {
    const auto [pm, wp] = keyAt(at);
    return Vec3(wp * pm.t);
  };
  const double da = nsToSec(kDa);
  const Vec3 accW = (posW(t + kDa) - 2.0 * posW(t) + posW(t - kDa)) / (da * da);
  g.linearAccelI = g.qWI.conjugate() * accW;
  g.magneticFieldI = g.qWI.conjugate() * spec_.imu.magFieldW;
  g.occludedFraction = occludedFraction(t);
  g.phase = phaseAt(t);
  if (g.phase && std::find(spec_.imu.magDistortionPhases.begin(), spec_.imu.magDistortionPhases.end(), g.phase->name) !=
                     spec_.imu.magDistortionPhases.end())
    g.magneticFieldI += spec_.imu.magDistortionUt;
  return g;
}

ImuReading Scenario::imuReading(TimeNs t) const {
  const ImuModel& m = spec_.imu;
  // Integer nanoseconds: the sample latched at r.t must be the one returned
  // for t = r.t exactly (floating point would land a nanosecond early).
  const TimeNs period = std::max<TimeNs>(1, std::llround(1e9 / m.rateHz));
  // Before the epoch the first pose holds, but samples keep coming with
  // fresh noise (a real chip is never frozen while the timeline waits).
  const int64_t index = t >= 0 ? t / period : -((-t + period - 1) / period);
  ImuReading r;
  r.index = index;
  r.t = index * period;
  const GroundTruth g = truth(r.t - msToNs(m.latencyMs));
  // The fusion's gravity estimate is the accelerometer's, offset by a
  // residual bias fixed in I: its "up" is off by the angle between the two,
  // which depends on how I is oriented. The fused R_R_I maps the biased up
  // onto the vertical, so it is the truth times the rotation taking the
  // biased up onto the true one (in I).
  const Vec3 upI = g.gravityI.normalized();
  const Vec3 biasI = unitVector(spec_.seed, 77) * (kGravity * std::tan(deg2rad(m.tiltBiasDeg)));
  const Vec3 biasedUpI = (g.gravityI + biasI).normalized();
  const Quat tiltI = Quat::FromTwoVectors(biasedUpI, upI);
  // Heading: IMUPLUS integrates the gyro about the vertical, so a scale error
  // turns the heading by that fraction of the vertical rotation so far.
  // Below the rate threshold the turn is not integrated at all: the heading
  // lacks the slow part of the vertical rotation.
  const TimeNs tl = r.t - msToNs(m.latencyMs);
  const Quat headingR(
      Eigen::AngleAxisd(m.gyroScaleError * verticalRotation(tl) - slowVerticalRotation(tl), Vec3::UnitZ()));
  const Vec3 noise = gaussian3(spec_.seed, kStreamImuOrientation, static_cast<uint64_t>(index)) * deg2rad(m.orientationNoiseDeg);
  r.qRI = (headingR * g.qRW * g.qWI * tiltI * expQuat(noise)).normalized();
  // Heading drift also shows in the gyro as a tiny rate about gravity; it is
  // below the noise and left out. The bias is constant in I.
  const Vec3 bias = unitVector(spec_.seed, 78) * deg2rad(m.gyroBiasDps);
  r.angularRateI = g.angularRateI + bias + gaussian3(spec_.seed, kStreamImuGyro, static_cast<uint64_t>(index)) * deg2rad(m.gyroNoiseDps);
  r.gravityI = biasedUpI * kGravity + gaussian3(spec_.seed, kStreamImuGravity, static_cast<uint64_t>(index)) * 0.01;
  r.linearAccelI = g.linearAccelI + gaussian3(spec_.seed, kStreamImuLinearAccel, static_cast<uint64_t>(index)) * m.accelNoiseMps2;
  r.magneticFieldI = g.magneticFieldI + gaussian3(spec_.seed, kStreamImuMagnetic, static_cast<uint64_t>(index)) * m.magNoiseUt;
  for (const FaultEvent& f : spec_.faults) {
    if (f.kind != FaultKind::kImuDrift || r.t < f.at) continue;
    const double seconds = nsToSec(std::min(r.t, f.at + f.duration) - f.at);
    const Vec3 rate = f.axisR * deg2rad(f.rateDegS);
    // The reference turns under the body: R_R'_I = D R_R_I. While it turns,
    // the gyro sees the turn too, in I.
    r.qRI = (expQuat(rate * seconds) * r.qRI).normalized();
    if (r.t < f.at + f.duration) r.angularRateI += r.qRI.conjugate() * rate;
  }
  return r;
}

Vec3 Scenario::acetabularAxis(TimeNs t) const {
  const Vec3 n0 = axisFromRadiographic(spec_.plan.side, spec_.plan.nativeRadiographic);
  const Quat q0 = pelvisMarkerAt(trackingStart()).q;
  const Quat qt = pelvisMarkerAt(t).q;
  return (qt * q0.conjugate()) * n0;  // Delta R_P applied to the native axis
}

AcetabularOrientation Scenario::acetabularOrientation(TimeNs t) const {
  return orientationFromAxis(spec_.plan.side, acetabularAxis(t)).value();
}

std::vector<FaultEvent> Scenario::faultsBetween(TimeNs from, TimeNs to) const {
  std::vector<FaultEvent> out;
  for (const FaultEvent& f : spec_.faults)
    if (f.at >= from && f.at < to) out.push_back(f);
  return out;
}

bool Scenario::faultActive(FaultKind kind, TimeNs t) const {
  for (const FaultEvent& f : spec_.faults)
    if (f.kind == kind && t >= f.at && t < f.at + f.duration) return true;
  return false;
}

TimeNs Scenario::timestampGlitch(FaultKind kind, TimeNs t) const {
  TimeNs ahead = 0;
  for (const FaultEvent& f : spec_.faults)
    if (f.kind == kind && t >= f.at && t < f.at + f.duration) ahead += f.ahead;
  return ahead;
}

TimeNs resolveSimEpoch(TimeNs requested, const Clock& clock) {
  return requested > 0 ? requested : clock.now();
}

}  // namespace paonav
