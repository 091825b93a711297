#pragma once
// Where a study case's IMU samples come from: straight from the scenario's
// model (an ideal register read-out), or through the product's path — the
// simulated BNO055 at register level (2^-14 quaternion LSB, 1/16 dps gyro,
// its calibration status, its heading re-zero at fusion start) read by the
// real driver (firmware-marker's Bno055Driver) on a manual clock.

#include <memory>
#include <optional>

#include "paonav/common/result.h"
#include "paonav/common/scenario.h"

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

}  // namespace paonav::validate
