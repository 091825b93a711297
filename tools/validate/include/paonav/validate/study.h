#pragma once
// A validation study (issue 8): the paper's plastic-bone protocol — pelvises,
// hips, random reorientations compared against a reference tracker — as a
// TOML file. Each case becomes a paonav::Scenario; the noise model says how
// far every simulated sensor is from the truth, and why (studies/paper.toml
// documents the source of every figure).

#include <string>
#include <vector>

#include "paonav/common/config.h"
#include "paonav/common/scenario.h"

namespace paonav::validate {

struct NoiseModel {
  double pixelNoiseSigma = 2.0;           // camera sensor noise, gray levels, 1 sigma
  double blurSigmaPx = 0.7;               // optics blur, pixels
  double imuOrientationNoiseDeg = 0.05;   // BNO055 fused quaternion white noise, 1 sigma per axis
  double imuTiltBiasDeg = 0.1;            // BNO055 roll/pitch offset
  double yawDriftDegPerMin = 0.5;         // BNO055 IMUPLUS heading drift
  double imuLatencyMs = 10.0;
  double registrationToleranceDeg = 0.5;  // registration device vs true APP, 1 sigma per axis
  double referenceNoiseDeg = 0.2;         // reference tracker (Polaris-like) angle noise, 1 sigma
  double occlusionFraction = 0.0;         // share of reorientations with the marker hidden
};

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
  std::vector<std::string> modes{"mekf", "paper", "marker-only", "imu-only"};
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
// geometry, noise, drift, occlusions and registration error.
Result<Scenario> scenarioForCase(const Study& study, const StudyCase& c);

}  // namespace paonav::validate
