#pragma once
// Wire messages of the marker (proto/paonav/v1): ImuSample from a driver
// sample, DeviceHealth from the driver's state and counters, the button's
// register_app Command, and the control socket's clock echo. Pure functions:
// the app stamps headers and sends.

#include <map>
#include <string>
#include <string_view>

#include "paonav/common/clock.h"
#include "paonav/marker/bno055/bno055_driver.h"
#include "paonav/v1/command.pb.h"
#include "paonav/v1/device.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/imu.pb.h"

namespace paonav::marker {

// Body of an ImuSample (the header is stamped by the caller).
void fillImuSample(const bno055::Sample& s, v1::ImuSample* out);

struct HealthInputs {
  bno055::DriverState state = bno055::DriverState::kReset;
  bool calibrated = false;
  bno055::CalibStatus calibration;
  double temperatureC = 0;
  double rateHz = 0;            // samples over the last interval
  double expectedRateHz = 100;
  double uptimeS = 0;
  std::string message;          // driver's last event
  std::map<std::string, uint64_t> counters;
  std::string version;
  // Errors seen during the last interval (any counter of trouble moved).
  bool recentTrouble = false;
};

// OK: streaming at rate, no trouble in the interval. DEGRADED: streaming but
// recovering, below rate or still calibrating. FAULT: no valid data.
v1::HealthLevel healthLevel(const HealthInputs& in);
void fillHealth(const HealthInputs& in, v1::DeviceHealth* out);

// The request handler of the control socket: a DeviceRequest{clock_probe}
// gets DeviceReply{clock_echo} with t2 = receivedNs, t3 = clock now just
// before serialising; anything else gets DeviceReply{error}.
std::string handleDeviceRequest(std::string_view request, TimeNs receivedNs, const Clock& clock,
                                const std::string& deviceId, uint64_t sessionId);

}  // namespace paonav::marker
