#pragma once
// What paonav-latency computes from one measurement window: latencies from
// the timestamps the nav states carry, drops per stage from the programs'
// counters, and each process's CPU from /proc.
//
// Latencies (all on the host clock; on loopback the device clocks are the
// host's, and the tracker's estimated offset is applied anyway):
//   capture_to_publish  the tracker's capture time of a frame (after the
//                       clock offset) -> publish time of the first nav state
//                       that carries its detection
//   imu_to_publish      an IMU sample's capture time (host clock, as paonavd
//                       stamps the nav header) -> the publish time of the nav
//                       state it triggered (not the ones published after frames)
//   capture_to_client   frame capture -> the nav state's arrival at this
//                       tool's subscriber (what a display sees, before drawing)
//   frame_processing    paonavd's own decode + pipeline time per frame

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "paonav/testing/loopback_system.h"

namespace paonav::latency {

struct Percentiles {
  size_t count = 0;
  double p50 = 0, p95 = 0, p99 = 0, max = 0;  // ms
};
// Nearest-rank percentiles of the values (ms); count 0 when empty.
Percentiles percentiles(std::vector<double> values);

struct FrameLatencies {
  std::vector<double> captureToPublishMs, imuToPublishMs, captureToClientMs, processingMs;
  uint64_t navStates = 0;
  uint64_t framesInNav = 0;            // distinct frame sequences carried by nav states
  uint64_t firstSequence = 0, lastSequence = 0;
};
FrameLatencies frameLatencies(const std::vector<hil::NavSample>& nav);

// utime + stime of a process, seconds (/proc/PID/stat); nullopt if gone.
std::optional<double> processCpuSeconds(pid_t pid);

// Counter differences between two health reports (b - a), by name.
std::map<std::string, double> counterDelta(const v1::DeviceHealth& a, const v1::DeviceHealth& b);

}  // namespace paonav::latency
