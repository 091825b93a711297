#pragma once
// IMU-to-marker calibration X = R_A_I (DESIGN §3 "Calibration", paper II.C),
// rotation-only hand-eye AX = XB after Park & Martin (1994).
//
// Each pair j holds R_C_A(j) (marker pose) and R_R_I(j) (IMU), taken while
// camera and IMU reference were still: R_C_A(j) X = R_C_R R_R_I(j). For every
// pair (i, j):
//   dA = R_C_A(i)^T R_C_A(j),  dB = R_R_I(i)^T R_R_I(j),  dA X = X dB,
//   b = log(dA) = X a,  a = log(dB),
//   M = sum b a^T,  X = M (M^T M)^(-1/2).
// The paper's eq. 15 as printed, (M^T M)^(-1/2) M^T, returns X^T with this M
// (tests/host/hand_eye_test.cpp proves it on synthetic data).
//
// Accuracy is set by the size of the calibration motions, not by the
// solver: a pose error e moves X by about e / |motion| across the motion
// axis. Measured (tests): 20 poses, marker noise 0.5 deg RMS, IMU 0.05 deg:
// tilts of 30 deg give ~0.27 deg mean error, tilts to ~55 deg plus spins to
// +-90 deg about the normal give ~0.14 deg. A joint chordal refinement of X
// and R_C_R on the absolute pairs (the ML estimate for isotropic noise) was
// measured to gain nothing over Park-Martin here; it stays available
// (options.refine) but is off by default.

#include <span>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"

namespace paonav::host {

struct HandEyePair {
  TimeNs t = 0;
  Quat qCA = Quat::Identity();  // R_C_A at the pair
  Quat qRI = Quat::Identity();  // R_R_I at the pair
};

struct HandEyeOptions {
  int minPairs = 4;
  // Motions smaller than this carry no axis information and are skipped, deg.
  double minMotionDeg = 3.0;
  // Rotation-axis spread: sqrt(lambda_min / lambda_max) of M^T M, i.e. the
  // ratio of the weakest to the strongest direction of sum a a^T. Below this
  // the axes are near-parallel and X is not determined about them.
  double minAxisSpread = 0.05;
  bool leaveOneOut = true;
  bool refine = false;           // joint (X, R_C_R) chordal refinement after Park-Martin
};

struct HandEyeResult {
  Quat qAI = Quat::Identity();   // X = R_A_I (refined when options.refine)
  Quat qAIParkMartin = Quat::Identity();  // the closed form alone
  Quat qCR = Quat::Identity();   // R_C_R implied by X (chordal mean over the pairs)
  int pairs = 0;
  int motions = 0;               // (i, j) motions used
  double minEigenvalue = 0.0;    // smallest eigenvalue of M^T M (rad^4, scaled by motions^2)
  double axisSpread = 0.0;       // sqrt(lambda_min / lambda_max), 0..1
  double residualRmsDeg = 0.0;   // angle between dA X and X dB over the motions
  double residualMaxDeg = 0.0;
  double poseResidualRmsDeg = 0.0;  // angle between R_C_A X and R_C_R R_R_I over the pairs
  double leaveOneOutRmsDeg = -1.0;  // angle between X without pair k and X, RMS over k
  double leaveOneOutMaxDeg = -1.0;
};

// Errors (kInvalidArgument): fewer than minPairs pairs, non-finite or
// non-unit quaternions. kDegenerate: too few usable motions or axis spread
// below minAxisSpread (the message says which axis to add).
Result<HandEyeResult> calibrateHandEye(std::span<const HandEyePair> pairs, const HandEyeOptions& options = {});

// The closed forms on the motion vectors (rad), for tests and the study:
// X = M (M^T M)^(-1/2), the right one ...
Result<Mat3> parkMartinRotation(std::span<const Vec3> a, std::span<const Vec3> b);
// Joint chordal refinement of X (and R_C_R) on the absolute pairs from X0.
Mat3 refineHandEye(std::span<const HandEyePair> pairs, const Mat3& X0, Mat3* qCROut = nullptr, int iterations = 50);
// ... and the paper's eq. 15 exactly as printed, U V^(-1/2) U^-1 M^T, which is X^T.
Result<Mat3> paperEq15AsPrinted(std::span<const Vec3> a, std::span<const Vec3> b);

}  // namespace paonav::host
