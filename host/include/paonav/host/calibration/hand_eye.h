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
// The error shown to the user is the jackknife standard error (a leave-one-
// out RMS is smaller than the true error by about sqrt(pairs - 1)).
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
  // Rotation-axis spread (axisSpreadOf: the same figure the pair collector
  // shows). Below this the axes are near-parallel and X is not determined
  // about them.
  double minAxisSpread = 0.2;
  // Jackknife over the pairs (leave each out, re-solve): the standard error
  // of X. Needs at least 4 pairs.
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
  double axisSpread = 0.0;       // axisSpreadOf(the IMU motions), 0..1
  // sigma_min / sigma_max of M = sqrt(lambda_min / lambda_max) of M^T M: how
  // well the closed form is conditioned. About axisSpread^2 (M^T M ~ (sum a a^T)^2);
  // not the axis spread.
  double conditioning = 0.0;
  double residualRmsDeg = 0.0;   // angle between dA X and X dB over the motions
  double residualMaxDeg = 0.0;
  double poseResidualRmsDeg = 0.0;  // angle between R_C_A X and R_C_R R_R_I over the pairs
  // Angle between X without pair k and X, RMS and largest over k. Not an
  // error estimate: each X without one pair shares all the others, so this
  // is about sqrt(pairs - 1) times smaller than X's actual error.
  double leaveOneOutRmsDeg = -1.0;
  double leaveOneOutMaxDeg = -1.0;
  // The jackknife standard error of X, degrees: sqrt((n-1)/n sum_k |log(X_k
  // Xbar^T)|^2) over the n leave-one-out solutions X_k (Xbar their mean), the
  // expected angle of X's error (RMS over the three axes combined), and the
  // same along the weakest axis alone. < 0: not computed.
  double standardErrorDeg = -1.0;
  double standardErrorMaxAxisDeg = -1.0;
};

// Spread of rotation axes: sqrt(lambda_min / lambda_max) of sum v v^T over
// the motions' rotation vectors v, 0 (all about one axis) .. 1 (isotropic):
// the RMS rotation about the weakest axis over that about the strongest.
double axisSpreadOf(std::span<const Vec3> motions);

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
