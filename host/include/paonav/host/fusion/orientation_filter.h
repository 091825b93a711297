#pragma once
// Orientation fusion of the marker (camera) and the IMU behind one interface
// (DESIGN §3 "Fusion"), selected by FusionKind:
//   mekf        (default) multiplicative error-state Kalman filter on SO(3):
//               6-D error [attitude R_C_A, alignment R_C_R]; IMU increments
//               drive the prediction, the marker corrects it, and R_C_R (which
//               drifts with the IMU's yaw) is estimated while the marker is seen.
//   paper       the published linear quaternion KF (eqs. 16-22) with sign
//               alignment and normalisation; R_C_R fixed at the first fix.
//   marker-only the marker alone (random-walk smoother with gating), no IMU.
//   imu-only    the IMU mapped into C with the alignment of the first fix.
//
// The frames: the marker measures R_C_A; the IMU gives R_R_I; with the
// calibration X = R_A_I and the alignment R_C_R,
//   R_C_A(t) = R_C_R · R_R_I(t) · R_A_I^T.
//
// Time: a filter holds its state at one time; propagate() moves it forward
// with the IMU orientation at the new time, update() corrects it at that
// time. Callers that need the estimate elsewhere clone and propagate a copy.
// Covariances are in rad^2, left-perturbation rotation vectors in C.

#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"

namespace paonav::host {

enum class FusionKind { kMekf, kPaper, kMarkerOnly, kImuOnly };
const char* fusionKindName(FusionKind kind);         // "mekf", "paper", "marker-only", "imu-only"
Result<FusionKind> parseFusionKind(std::string_view name);

struct FusionOptions {
  FusionKind kind = FusionKind::kMekf;
  // Marker orientation noise, 1 sigma per axis, degrees (IPPE at ~0.15 m).
  double markerSigmaDeg = 0.5;
  // IMU increment noise, random-walk density, deg/sqrt(s): the fused BNO055
  // quaternion's short-term relative accuracy.
  double imuIncrementSigmaDegPerSqrtS = 0.1;
  // Attitude random walk without an IMU (marker-only), deg/sqrt(s).
  double markerOnlyRandomWalkDegPerSqrtS = 20.0;  // reorientation moves at up to ~15 deg/s
  // Drift of the alignment R_C_R (IMU yaw drift, pelvis micro-motion), deg/sqrt(s).
  double alignmentRandomWalkDegPerSqrtS = 0.05;
  // Absolute accuracy of the IMU orientation (tilt bias + noise), degrees:
  // how strongly R_R_I ties R_C_A to R_C_R at an optical update.
  double imuAbsoluteSigmaDeg = 0.3;
  double initialAlignmentSigmaDeg = 2.0;
  // paper: process noise per second on each quaternion component.
  double paperProcessNoisePerS = 1e-4;
  double gateChi2 = 16.27;              // 3 dof, p = 0.999
  double opticalTimeoutS = 0.25;
  // Consecutive gated updates after which the filter re-initialises from the
  // marker (a wrong initialisation must not lock the filter out forever).
  int reinitAfterRejections = 15;
  // Camera/IMU consistency (DESIGN §7): the NIS of the last
  // consistencyWindow accepted updates (mekf: the stacked 6-dof
  // marker + IMU-tie innovation, others the 3-dof marker one) summed and
  // tested against the chi-square quantile of their total dof at
  // consistencyP; or consistencyGatedRun gated updates in a row. Either
  // flags `disagreement` until a full window is consistent again.
  int consistencyWindow = 10;
  double consistencyP = 0.999;
  int consistencyGatedRun = 5;
  // The slow half of the check (alignment_drift.h), for filters that
  // estimate R_C_R: the alignment moving beyond its random walk and its
  // uncertainty (chi-square at consistencyP) against any of its estimates of
  // the last consistencyDriftWindowS seconds flags `disagreement` too
  // (0: off). 10 s flags a steady drift of more than ~0.09 deg/s (derivation
  // in alignment_drift.h) and not the 3 deg/min heading drift a consistent
  // run may have.
  double consistencyDriftWindowS = 10.0;
};

struct MarkerObservation {
  TimeNs t = 0;                   // host ns; the filter must be at t
  Quat qCA = Quat::Identity();    // R_C_A measured
  double sigmaDeg = 0.0;          // 1 sigma per axis; <= 0: options.markerSigmaDeg
};

struct FusionUpdate {
  bool accepted = false;
  bool initialised = false;       // this observation (re)initialised the filter
  bool gated = false;             // rejected by the innovation gate
  double nis = 0.0;               // normalised innovation squared (3 dof)
  std::string reason;             // why not accepted
};

struct FilterEstimate {
  TimeNs t = 0;
  bool valid = false;
  Quat qCA = Quat::Identity();    // R_C_A
  Quat qCR = Quat::Identity();    // R_C_R
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // attitude, rad^2
  double sigmaDeg = 0.0;          // sqrt of the largest eigenvalue, degrees
  double alignmentSigmaDeg = 0.0;
  double timeSinceOpticalS = -1.0;  // < 0: never
  bool optical = false;           // accepted update within opticalTimeoutS
  uint64_t updatesAccepted = 0, updatesRejected = 0;
  double lastNis = 0.0;
  double quality = 0.0;           // 0..1
  // Camera/IMU consistency (see FusionOptions::consistencyWindow).
  bool disagreement = false;      // the window or a gated run says camera and IMU disagree
  double consistencyNis = 0.0;    // NIS summed over the window
  double consistencyBound = 0.0;  // its chi-square bound
  int consistencyUpdates = 0;     // updates in the window
  int gatedRun = 0;               // gated updates in a row
  uint64_t reinitialisations = 0; // re-initialisations after a run of rejections
  bool alignmentDrifting = false; // R_C_R moved beyond its model (consistencyDriftWindowS)
  double alignmentDriftDeg = 0.0; // the largest such move at the last update, degrees,
  double alignmentDriftS = 0.0;   // and over how many seconds
};

class OrientationFilter {
 public:
  virtual ~OrientationFilter() = default;
  virtual FusionKind kind() const = 0;
  virtual bool needsImu() const = 0;

  // X = R_A_I. Errors: kInvalidArgument for a non-finite/non-unit quaternion.
  // Changing it resets the filter.
  virtual Status setCalibration(const Quat& qAI) = 0;
  virtual void clearCalibration() = 0;
  virtual void reset() = 0;

  // Move the state to t (ns, not before the filter's time) with R_R_I(t)
  // when the IMU covers t. Errors: kOutOfRange (t in the past),
  // kInvalidArgument (bad quaternion); state unchanged on error.
  virtual Status propagate(TimeNs t, const std::optional<Quat>& qRI) = 0;
  // Correct with a marker observation at the filter's time (propagate first).
  // Errors: kInvalidArgument (bad quaternion), kOutOfRange (observation time
  // differs from the filter's); gating is not an error (FusionUpdate says).
  virtual Result<FusionUpdate> update(const MarkerObservation& z) = 0;

  virtual FilterEstimate estimate() const = 0;
  virtual TimeNs time() const = 0;
  virtual std::unique_ptr<OrientationFilter> clone() const = 0;
};

std::unique_ptr<OrientationFilter> makeOrientationFilter(const FusionOptions& options);

// Shared helpers.
Status validateQuat(const Quat& q, const char* what, double tol = 1e-2);
double qualityFrom(double sigmaDeg, bool optical);
// Chi-square quantile for `dof` degrees of freedom at probability p
// (Wilson-Hilferty; within 1 % for dof >= 3 at p = 0.999).
double chiSquareQuantile(int dof, double p);

}  // namespace paonav::host
