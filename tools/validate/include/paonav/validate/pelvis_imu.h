#pragma once
// The what-if IMU on the tracking unit (issue 15 part 6): a second BNO055,
// fixed to the camera, reporting R_R'_C, the camera in its own
// gravity-aligned reference R'. It is a chip of the marker IMU's kind with
// its own error draws (PelvisImuErrors): heading drift of its own sign and
// size, an accelerometer offset fixed in its body (an orientation-dependent
// tilt), a gyro scale error on its own heading changes, latency and white
// noise. It is fed directly (no register path).

#include <cstdint>

#include "paonav/common/scenario.h"
#include "paonav/validate/study.h"

namespace paonav::validate {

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
