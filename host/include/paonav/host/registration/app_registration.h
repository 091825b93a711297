#pragma once
// Anatomy registration (DESIGN §3, paper II.D): the marker sits on the
// registration device, out of the camera's view; with the device, marker
// axes = APP axes (R_P_A = I), so from the IMU alone
//   R_R_P = R_R_I(reg) · R_A_I^T,
// with R_R_I(reg) the quaternion average over a still window of 1-2 s.

#include <optional>
#include <span>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"
#include "paonav/host/time/imu_buffer.h"

namespace paonav::host {

struct RegistrationOptions {
  double minWindowS = 1.0;      // the window must span at least this
  double maxWindowS = 2.0;      // only the newest maxWindowS are used
  double maxMotionDeg = 0.5;    // largest rotation within the window
  int minSamples = 20;
  double maxGapS = 0.1;         // a hole in the stream breaks the window
  int minCalibGyro = 3;         // BNO055 CALIB_STAT (IMUPLUS: gyro and accel matter)
  int minCalibAccel = 1;
};

struct RegistrationResult {
  Quat qRP = Quat::Identity();      // R_R_P
  Quat qRIMean = Quat::Identity();  // averaged R_R_I(reg)
  double motionDeg = 0.0;           // largest pairwise rotation in the window
  double rmsDeviationDeg = 0.0;     // samples around the mean
  int samples = 0;
  TimeNs tStart = 0, tEnd = 0;
};

// samples: the IMU window, increasing time (host ns); qAI: calibration R_A_I
// (nullopt: not calibrated). Errors: kPrecondition with a sentence saying
// why (no calibration, window too short, moved, IMU not calibrated),
// kInvalidArgument for bad quaternions or unordered times.
Result<RegistrationResult> registerApp(std::span<const ImuMeasurement> samples, const std::optional<Quat>& qAI,
                                       const RegistrationOptions& options = {});

}  // namespace paonav::host
