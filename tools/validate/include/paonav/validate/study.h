#pragma once
// A validation study (issue 8): the paper's plastic-bone protocol — pelvises,
// hips, random reorientations compared against a reference tracker — as a
// TOML file. Each case becomes a paonav::Scenario; the noise model says how
// far every simulated sensor is from the truth, and why (studies/paper.toml
// documents the source of every figure).

#include <optional>
#include <string>
#include <vector>

#include "paonav/common/config.h"
#include "paonav/common/scenario.h"

namespace paonav::validate {

// Every error source of the study, each with its magnitude (studies/*.toml
// say where each figure comes from). Scenario-level sources are applied by
// scenarioForCase; host-level ones (intrinsics, JPEG, register path, clock,
// reference) by the runner through drawCaseErrors. Per-case random errors are
// drawn from the case seed, so a case sees the same errors in every mode.
struct NoiseModel {
  // Camera image.
  double pixelNoiseSigma = 2.0;           // camera sensor noise, gray levels, 1 sigma
  double blurSigmaPx = 0.7;               // optics blur, pixels
  int jpegQuality = 0;                    // frames through TurboJPEG at this quality (0: raw GRAY8)
  double lineTimeUs = 0.0;                // rolling shutter row time (0: global shutter)
  bool motionBlur = false;                // integrate the motion over the exposure
  double exposureUs = 8000.0;
  // Camera model the host is given: the renderer's, off by a calibration error.
  double intrinsicsFocalRel = 0.0;        // fx, fy relative error, 1 sigma
  double intrinsicsCentrePx = 0.0;        // cx, cy error, px at the native size, 1 sigma
  double intrinsicsDistortion = 0.0;      // k1 (and k2 / 2) error, 1 sigma
  // The printed marker.
  double printScaleRel = 0.0;             // black square's size relative error, 1 sigma
  double cornerErrorMm = 0.0;             // in-plane corner position error, mm, 1 sigma per axis
  double flatnessMm = 0.0;                // out-of-plane corner error, mm, 1 sigma
  // BNO055.
  double imuOrientationNoiseDeg = 0.05;   // fused quaternion white noise, 1 sigma per axis
  double imuTiltBiasDeg = 0.1;            // accelerometer offset in the BODY frame, as the tilt it gives
  double gyroScaleError = 0.0;            // scale-factor error, 1 sigma (signed per case)
  // IMUPLUS heading drift, 1 sigma of a zero-mean normal drawn per case and
  // per chip (sign and size): the marker IMU's and the pelvis what-if IMU's
  // are independent draws, two chips do not drift in lockstep.
  double yawDriftDegPerMin = 0.5;
  double imuLatencyMs = 10.0;
  double imuRateThresholdDps = 0.0;       // IMUPLUS ignores slower rotation (ImuModel); 0: off
  bool bno055Registers = false;           // samples through the simulated chip and the real driver
  double clockOffsetErrorMs = 0.0;        // host's marker-vs-tracker clock offset error, 1 sigma
  // Workflow and anatomy.
  double waitBeforeT0S = 0.0;             // registration to t0, seconds
  double pelvisMotionDeg = 0.0;           // pelvis rotation per reorientation move, 1 sigma per axis
  double registrationToleranceDeg = 0.5;  // registration device vs true APP, 1 sigma per axis
  // The reference tracker (Polaris-like): its own APP registration (a fixed
  // rotation per case) and its bodies' orientation noise per measurement
  // (3-D, on the fragment's rotation; both bodies together).
  double referenceRegistrationDeg = 0.0;
  double referenceNoiseDeg = 0.2;
  double occlusionFraction = 0.0;         // share of reorientations with the marker hidden
  // Hidden reorientations come in contiguous stretches of this many (move
  // and hold each, one occlusion over the whole stretch); 1: each hidden
  // reorientation chosen on its own.
  int occlusionRun = 1;
  // The host's native acetabular axis comes from its own source (its plan),
  // not the reference's: a per-case rotation of the true native axis, 1 sigma
  // per axis, degrees. It enters every measurement of a case unattenuated.
  double nativeAxisErrorDeg = 0.0;
};

// A fusion mode of the study, from "NAME" or "NAME:OPTION,OPTION,...":
//   frame       read the estimate at the last frame instant (after its update),
//               where the paper reads its filter, instead of at the display time
//   q=X         paper: process noise per second on each quaternion component
//   r=X         marker orientation noise, degrees (markerSigmaDeg)
//   pelvis-imu  what-if: an IMU on the tracking unit turns the marker IMU's
//               samples into the camera frame, compensating pelvis motion
struct ModeSpec {
  std::string label;                      // as written, used in every output
  std::string kind;                       // mekf, paper, marker-only, imu-only
  bool readAtFrame = false;
  std::optional<double> paperProcessNoisePerS;
  std::optional<double> markerSigmaDeg;
  bool pelvisImu = false;
};
Result<ModeSpec> parseModeSpec(const std::string& text);

struct StudyCase {
  std::string name;                       // "P1 L"
  int pelvis = 1;
  Side side = Side::kLeft;
  AnglePair native{52.0, 12.0};           // radiographic, degrees
  double cameraDistanceM = 0.16;
  double markerSizeM = 0.035;
  double markerTiltDeg = 25.0;
  uint64_t seed = 1;
};

struct Study {
  std::string name = "paper";
  std::string description;
  int reorientations = 20;
  double reorientMinDeg = 5.0;
  double reorientMaxDeg = 20.0;
  int calibrationPoses = 12;
  std::vector<std::string> modes{"mekf", "paper", "marker-only", "imu-only"};  // ModeSpec texts
  NoiseModel noise;
  std::vector<StudyCase> cases;
};

// The study that mirrors the paper (3 pelvises x 2 hips x 20 reorientations),
// embedded from tools/validate/studies/paper.toml at build time.
const char* defaultStudyToml();
Result<Study> defaultStudy();
Result<Study> loadStudy(const std::string& path);  // "" = default study
Result<Study> parseStudy(const TomlDocument& doc);

// The scenario one case runs on: the built-in workflow with the case's plan,
// geometry, noise, drift, occlusions and registration error, its printed
// marker's errors, gyro scale error, pelvis motion and camera shutter.
Result<Scenario> scenarioForCase(const Study& study, const StudyCase& c);
// The occlusions of a case on its generated scenario (occlusion_fraction,
// occlusion_run); an error when the stretches cannot be separated.
Result<std::vector<Occlusion>> occlusionsForCase(const Study& study, const StudyCase& c, const Scenario& sc);

// The what-if IMU on the tracking unit (a second BNO055 on the pelvis): its
// own chip's errors, drawn from the case seed independently of the marker's,
// at the study's magnitudes.
struct PelvisImuErrors {
  double yawOffsetDeg = -23.0;            // heading of its reference at time 0 (arbitrary)
  double yawDriftDegPerMin = 0.0;         // signed
  Vec3 accelOffsetC = Vec3::Zero();       // accelerometer offset in its body (the camera), m/s^2
  double gyroScaleError = 0.0;            // signed fraction
  double latencyMs = 0.0;
  double orientationNoiseDeg = 0.0;
};

// The host-side errors of one case, drawn from its seed.
struct CaseErrors {
  CameraIntrinsics hostIntrinsics;        // what the host is told, at the native size
  TimeNs clockOffsetErrorNs = 0;          // added to every IMU timestamp
  Quat qReferenceRegistration = Quat::Identity();  // reference's APP frame error, R_P_P'
  // The reference's body error at the t0 capture (R_P' measured at t0 is off
  // by it): one per case, in every measurement of the case.
  Quat qReferenceBodyAtT0 = Quat::Identity();
  AnglePair hostNative;                   // the native angles the host's plan is given
  PelvisImuErrors pelvisImu;
};
CaseErrors drawCaseErrors(const Study& study, const StudyCase& c, const CameraIntrinsics& native);

}  // namespace paonav::validate
