#pragma once
// Where a study case's IMU samples come from: straight from the scenario's
// model (an ideal register read-out), or through the product's path — the
// simulated BNO055 at register level (2^-14 quaternion LSB, 1/16 dps gyro,
// its calibration status, its heading re-zero at fusion start) read by the
// real driver (firmware-marker's Bno055Driver) on a manual clock. Also the
// what-if pelvis IMU (PelvisImu), a second chip of its own.

#include <cstdint>
#include <memory>
#include <optional>

#include "paonav/common/result.h"
#include "paonav/common/scenario.h"
#include "paonav/validate/study.h"

namespace paonav::validate {

struct ImuSample {
  TimeNs t = 0;                  // scenario time the sample was latched, ns
  Quat qRI = Quat::Identity();   // R_R_I in the source's reference R
  Vec3 angularRateI = Vec3::Zero();  // rad/s
  int calibSys = 3, calibGyro = 3, calibAccel = 3;
};

class ImuSource {
 public:
  // registers: through the simulated chip and the driver. Errors: the driver
  // does not reach streaming within the scenario's first second.
  static Result<std::unique_ptr<ImuSource>> create(const Scenario& scenario, bool registers);
  virtual ~ImuSource() = default;
  // The sample latched at scenario time t (on the IMU's sample grid);
  // nullopt when the source has none for t (the driver missed it).
  virtual std::optional<ImuSample> sample(TimeNs t) = 0;
  // R_R'_R: the source's reference relative to the scenario's R (the chip
  // re-zeroes its heading when its fusion starts). Identity for the model.
  virtual Quat referenceFix() const = 0;
};

// The what-if IMU on the tracking unit (issue 15 part 6): a second BNO055,
// fixed to the camera, reporting R_R'_C, the camera in its own
// gravity-aligned reference R'. It is a chip of the marker IMU's kind with
// its own error draws (PelvisImuErrors): heading drift of its own sign and
// size, an accelerometer offset fixed in its body (an orientation-dependent
// tilt), a gyro scale error on its own heading changes, latency and white
// noise. It is fed directly (no register path).
class PelvisImu {
 public:
  PelvisImu(const Scenario& scenario, const PelvisImuErrors& errors) : scenario_(scenario), errors_(errors) {}
  // The reading latched at scenario time t; `index` picks its noise sample.
  Quat reading(TimeNs t, uint64_t index) const;

 private:
  const Scenario& scenario_;
  PelvisImuErrors errors_;
};

}  // namespace paonav::validate
