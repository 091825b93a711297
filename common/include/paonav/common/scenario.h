#pragma once
// The scenario model shared by every simulated device, the HIL tests, the
// demo and the validation study: the ground-truth motion of the augmented
// marker relative to the camera (rigid to the pelvis) over one surgical
// workflow, in named phases, plus the camera, marker, IMU noise and drift,
// occlusions and faults.
//
// Time is scenario time: ns since the scenario's epoch. Processes that follow
// one timeline share the epoch as a CLOCK_MONOTONIC value (--sim-epoch), so
// scenario time = monotonic now - epoch. Before 0 the first pose holds, after
// the end the last.
//
// Frames (DESIGN §2): C camera, A marker, I IMU body, R IMU reference
// (gravity aligned, yaw drifting), P anterior pelvic plane, W world (z up,
// gravity = -z; the operating table).

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "paonav/common/acetabular.h"
#include "paonav/common/clock.h"
#include "paonav/common/config.h"
#include "paonav/common/geometry.h"
#include "paonav/common/result.h"

namespace paonav {

enum class PhaseKind {
  kIdle,              // marker still in front of the camera, nothing asked of the user
  kCalibrationMove,   // hand-held marker moving between calibration poses
  kCalibrationHold,   // held still at a calibration pose: a pair can be taken
  kTransfer,          // marker carried away from / back to the camera's view
  kRegistration,      // marker still on the registration device (APP), not seen
  kAttach,            // marker on the fragment, still, seen: tracking starts (t0)
  kReorientMove,      // surgeon reorienting the fragment
  kReorientHold,      // fragment held at a new orientation: a study measurement
};
const char* phaseKindName(PhaseKind kind);

struct Phase {
  std::string name;   // "calibration-3", "registration", "attach", "reorient-7", ...
  PhaseKind kind = PhaseKind::kIdle;
  TimeNs start = 0;
  TimeNs end = 0;
  int index = 0;      // pose or reorientation number within its kind, from 1
  TimeNs mid() const { return start + (end - start) / 2; }
};

struct MarkerSpec {
  std::string dictionary = "DICT_4X4_50";  // an OpenCV predefined dictionary name
  int id = 7;
  double sizeM = 0.035;                    // black square side, metres (what the host is told)
  // The print is not perfect: the black square is printed at sizeM * printScale
  // (printer scaling, paper shrink), and each corner (aruco order TL, TR, BR,
  // BL) sits cornerErrorM off its place, in A: x, y in the printed face
  // (print and cutting error), z out of it (the print is not flat on its
  // backing). The renderer draws the marker through these corners.
  double printScale = 1.0;
  std::array<Vec3, 4> cornerErrorM{Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

struct ImuModel {
  double rateHz = 100.0;            // BNO055 fusion output rate
  double orientationNoiseDeg = 0.05;// white noise of the fused quaternion, 1 sigma per axis
  // Roll/pitch error of the fusion from a residual accelerometer offset. The
  // offset is fixed in the body frame I (a seeded direction, magnitude
  // g * tan(tiltBiasDeg)), so the tilt error it causes depends on the
  // orientation: it does not cancel between calibration, registration and t0.
  double tiltBiasDeg = 0.1;
  // Gyro scale-factor error (fraction, signed): IMUPLUS integrates heading
  // from the gyro, so the heading error is this times the rotation about the
  // vertical since the fusion started. Tilt is held by the accelerometer.
  double gyroScaleError = 0.0;
  // IMUPLUS rate threshold, deg/s (0: off): the chip's fusion treats
  // rotation slower than this as gyro offset and does not integrate it, so
  // the heading misses every slow turn (tilt is held by the accelerometer).
  // Reported, not specified: boschsensortec/BNO055_SensorAPI#12 ("a threshold
  // to prevent drift under small movements"; static at ~3 deg/s, correct
  // above 5-10 deg/s), Arduino_NineAxesMotion#3 (freezes below ~0.35 rad/s).
  double slowRotationThresholdDps = 0.0;
  double yawOffsetDeg = 37.0;       // heading of R relative to W at time 0 (arbitrary in IMUPLUS)
  double yawDriftDegPerMin = 0.5;   // IMUPLUS heading drift
  double gyroNoiseDps = 0.1;        // angular-rate white noise, deg/s, 1 sigma
  double gyroBiasDps = 0.05;        // angular-rate bias magnitude, deg/s
  double latencyMs = 10.0;          // fusion output lags the true motion
  double calibrationSettleS = 3.0;  // CALIB_STAT reaches 3 after this long
  double temperatureC = 31.0;
  // Magnetometer: the earth's field in W (x, y horizontal, z up), in uT; the
  // default is a mid-European field (20 uT horizontal, 44 uT down).
  Vec3 magFieldW = Vec3(20.0, 0.0, -44.0);
  double magNoiseUt = 0.3;          // white noise, uT, 1 sigma per axis
  // Distortion near metal (surgical instruments, the table): a hard-iron
  // field added in I while the marker is within the phases named here. Zero
  // by default (the magnetometer reads the earth's field only).
  Vec3 magDistortionUt = Vec3::Zero();
  std::vector<std::string> magDistortionPhases;
  double accelNoiseMps2 = 0.02;     // accelerometer white noise, m/s^2, 1 sigma
};

struct CameraSimModel {
  CameraIntrinsics intrinsics;      // at the native size; the renderer scales to --size
  double fps = 30.0;
  double pixelNoiseSigma = 2.0;     // gray levels, 1 sigma, additive
  double blurSigmaPx = 0.7;         // optics/motion blur
  double exposureUs = 8000.0;
  double analogueGain = 2.0;
  double brightness = 1.0;          // scales the whole image (exposure)
  // Rolling shutter: row v is exposed lineTimeUs * (v - height / 2) after the
  // frame's time (0: global shutter). At the native size; scaled with rows.
  double lineTimeUs = 0.0;
  // Motion blur: the image integrates the marker's motion over the exposure
  // (exposureUs) instead of freezing it at the frame time.
  bool motionBlur = false;
  double paperGray = 235.0;         // gray level of the marker's white
  double inkGray = 25.0;            // gray level of the marker's black
};

// The marker is hidden from the camera over [start, end): fraction 1 is full
// occlusion, less covers that fraction of the marker from one side.
struct Occlusion {
  TimeNs start = 0;
  TimeNs end = 0;
  double fraction = 1.0;
};

enum class FaultKind {
  kImuNackBurst,      // the BNO055 NACKs every transfer for `duration`
  kImuCorruptBytes,   // `count` reads return corrupted bytes (clock-stretch glitch)
  kImuSelfReset,      // the BNO055 resets itself to CONFIG mode
  kImuFrozenOutput,   // the quaternion registers stop updating for `duration`
  kCameraBlackout,    // the camera delivers black frames for `duration`
  // The IMU's orientation turns away from the truth at `rateDegS` about
  // `axisR` (in R) for `duration`, and keeps the angle reached afterwards; its
  // gyro reports the same turn, so the stream is consistent with itself (a
  // spoofed or broken IMU that only the camera can contradict).
  kImuDrift,
  // A device clock glitch: samples latched (IMU) or exposed (camera) within
  // [at, at + duration) carry a capture time `ahead` later than the truth.
  // A duration shorter than one sample period glitches one sample.
  kImuTimestampGlitch,
  kCameraTimestampGlitch,
};
const char* faultKindName(FaultKind kind);
Result<FaultKind> parseFaultKind(const std::string& name);

struct FaultEvent {
  FaultKind kind = FaultKind::kImuSelfReset;
  TimeNs at = 0;
  TimeNs duration = 0;
  int count = 1;
  double rateDegS = 0.0;          // kImuDrift: deg/s
  Vec3 axisR = Vec3::UnitZ();     // kImuDrift: unit axis in R (z: heading, the IMUPLUS failure)
  TimeNs ahead = 0;               // k*TimestampGlitch: added to the capture time, ns
};

// The plan: which hip and its native (pre-reorientation) acetabular orientation.
struct PlanSpec {
  Side side = Side::kRight;
  AnglePair nativeRadiographic{52.0, 12.0};  // dysplastic hip: steep, little anteversion
};

// Generator parameters of the motion; the default scenario is these defaults.
struct MotionSpec {
  double idleS = 2.0;
  int calibrationPoses = 12;
  double calibrationMoveS = 1.0;
  double calibrationHoldS = 1.6;
  double calibrationTiltDeg = 30.0;  // typical rotation of a calibration pose from the base
  double calibrationDistanceM = 0.20;
  double transferS = 2.0;
  double registrationS = 5.0;
  // Registration to t0: the marker lies still, out of view, this long after
  // the registration (the osteotomy; minutes in an operation), before it is
  // carried to the fragment. 0: carried at once.
  double waitBeforeT0S = 0.0;
  // The pelvis is not fixed on the table: in each reorientation move it turns
  // by a random rotation of this size (1 sigma per axis, degrees) and stays
  // there. The camera moves with it; the marker's IMU sees it.
  double pelvisMotionDeg = 0.0;
  double attachS = 4.0;
  int reorientations = 20;
  double reorientMoveS = 1.5;
  double reorientHoldS = 2.0;
  double reorientMinDeg = 5.0;       // fragment rotation from its native orientation
  double reorientMaxDeg = 20.0;
  double endS = 3.0;
  double markerDistanceM = 0.16;     // camera to marker on the fragment
  double markerTiltDeg = 25.0;       // marker normal vs optical axis at t0 (0: frontal)
  double pivotOffsetM = 0.035;       // acetabular centre to marker, metres
};

struct ScenarioSpec {
  std::string name = "default";
  uint64_t seed = 1;
  MarkerSpec marker;
  ImuModel imu;
  CameraSimModel camera;
  PlanSpec plan;
  MotionSpec motion;
  // R_A_I: the IMU mounting in the marker, found by calibration.
  Quat qAI = Quat::Identity();
  // R_W_P: the pelvis on the table; R_P_C, t_P_C: camera on the pelvis.
  Quat qWP = Quat::Identity();
  Pose camInPelvis;  // T_P_C
  // The registration device is not perfect: during registration the marker
  // sits at R_P_A = qRegistrationError instead of the identity.
  Quat qRegistrationError = Quat::Identity();
  std::vector<Occlusion> occlusions;
  std::vector<FaultEvent> faults;
};

// Ground truth at one instant.
struct GroundTruth {
  TimeNs t = 0;
  Pose cameraMarker;          // T_C_A
  Pose pelvisMarker;          // T_P_A
  Quat qRI;                   // R_R_I, no noise, no latency
  Quat qWI;                   // R_W_I
  Quat qRW;                   // R_R_W (yaw offset + drift)
  Vec3 angularRateI;          // rad/s, in I
  Vec3 gravityI;              // m/s^2, in I (+9.81 along up)
  Vec3 linearAccelI;          // m/s^2, in I: the marker's acceleration in W (second derivative of its position)
  Vec3 magneticFieldI;        // uT, in I: the earth's field (plus any distortion of the phase)
  double occludedFraction = 0;// 0 visible .. 1 hidden
  const Phase* phase = nullptr;
};

// One simulated IMU reading: what an ideal BNO055 would put in its registers.
struct ImuReading {
  TimeNs t = 0;               // scenario time the sample is latched
  int64_t index = 0;          // sample number, floor(t * rate); negative before the epoch
  Quat qRI;                   // with noise, bias, drift and latency
  Vec3 angularRateI;          // rad/s
  Vec3 gravityI;              // m/s^2
  Vec3 linearAccelI;          // m/s^2, with accelerometer noise
  Vec3 magneticFieldI;        // uT, with magnetometer noise
};

class Scenario {
 public:
  // "" or "default": the built-in scenario; otherwise a TOML file.
  static Result<Scenario> load(const std::string& spec);
  static Result<Scenario> fromToml(const TomlDocument& doc);
  static Scenario builtIn();
  static Result<Scenario> fromSpec(ScenarioSpec spec);

  const ScenarioSpec& spec() const { return spec_; }
  TimeNs duration() const { return duration_; }
  const std::vector<Phase>& phases() const { return phases_; }
  const Phase* phaseAt(TimeNs t) const;
  const Phase* findPhase(std::string_view name) const;
  std::vector<const Phase*> phasesOfKind(PhaseKind kind) const;

  GroundTruth truth(TimeNs t) const;
  // R_W_P at t: spec().qWP until the first pelvis motion.
  Quat pelvisInWorld(TimeNs t) const;
  ImuReading imuReading(TimeNs t) const;
  double occludedFraction(TimeNs t) const;
  // t0: the middle of the attach phase, when tracking is started.
  TimeNs trackingStart() const;
  // True acetabular axis n(t) in P, and its angles, for the plan's hip.
  Vec3 acetabularAxis(TimeNs t) const;
  AcetabularOrientation acetabularOrientation(TimeNs t) const;
  // The faults active at t (duration > 0) or firing in [from, to) (instant ones).
  std::vector<FaultEvent> faultsBetween(TimeNs from, TimeNs to) const;
  bool faultActive(FaultKind kind, TimeNs t) const;
  // The capture-time error of a sample taken at t (k*TimestampGlitch), ns.
  TimeNs timestampGlitch(FaultKind kind, TimeNs t) const;

 private:
  struct Key {
    TimeNs t;
    Pose pelvisMarker;  // T_P_A
    Quat qWP;           // R_W_P
  };
  // The two interpolated together (the same minimum-jerk profile).
  std::pair<Pose, Quat> keyAt(TimeNs t) const;
  Pose pelvisMarkerAt(TimeNs t) const { return keyAt(t).first; }
  // Rotation about the world vertical integrated since time 0, radians (the
  // heading a gyro scale error multiplies), on the IMU's sample grid.
  double verticalRotation(TimeNs t) const { return sampled(verticalRotation_, t); }
  // The part of it turned slower than the IMU's rate threshold, radians.
  double slowVerticalRotation(TimeNs t) const { return sampled(slowVerticalRotation_, t); }
  double sampled(const std::vector<double>& v, TimeNs t) const;
  void generate();

  ScenarioSpec spec_;
  std::vector<Phase> phases_;
  std::vector<Key> keys_;
  std::vector<double> verticalRotation_;  // per IMU period from verticalStart_
  std::vector<double> slowVerticalRotation_;
  TimeNs verticalStart_ = 0;
  TimeNs duration_ = 0;
};

// Shared timeline between processes: --sim-epoch NS (CLOCK_MONOTONIC).
// 0 means "now" for a process that starts the timeline.
TimeNs resolveSimEpoch(TimeNs requested, const Clock& clock);

}  // namespace paonav
