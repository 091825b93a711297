#include "latency_stats.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace paonav::latency {

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.count = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  p.p50 = rank(0.50);
  p.p95 = rank(0.95);
  p.p99 = rank(0.99);
  p.max = v.back();
  return p;
}

FrameLatencies frameLatencies(const std::vector<hil::NavSample>& nav) {
  FrameLatencies out;
  std::set<uint64_t> seen;
  TimeNs lastCapture = -1;
  for (const hil::NavSample& s : nav) {
    const v1::NavState& n = s.nav;
    ++out.navStates;
    const TimeNs publish = n.header().publish_time_ns();
    const TimeNs capture = n.header().capture_time_ns();
    // paonavd also publishes after each frame, stamped with the newest IMU
    // time (or the frame's): only the first state of a new IMU time is one
    // that sample triggered.
    const bool byFrame = n.has_detection() && capture == n.detection().frame_host_time_ns();
    if (capture != lastCapture && !byFrame) out.imuToPublishMs.push_back(nsToMs(publish - capture));
    lastCapture = capture;
    if (!n.has_detection() || n.detection().frame_capture_time_ns() == 0) continue;
    const uint64_t seq = n.detection().frame_sequence();
    if (!seen.insert(seq).second) continue;  // only the first nav state carrying a frame
    // offset = device - host (paonavd's ClockSync), so host = device - offset.
    const TimeNs offset = static_cast<TimeNs>(std::llround(n.latency().tracker_clock_offset_ms() * 1e6));
    const TimeNs captureHost = n.detection().frame_capture_time_ns() - offset;
    out.captureToPublishMs.push_back(nsToMs(publish - captureHost));
    out.captureToClientMs.push_back(nsToMs(s.received - captureHost));
    out.processingMs.push_back(n.latency().frame_processing_ms());
  }
  out.framesInNav = seen.size();
  if (!seen.empty()) {
    out.firstSequence = *seen.begin();
    out.lastSequence = *seen.rbegin();
  }
  return out;
}

std::optional<double> processCpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!f || !std::getline(f, line)) return std::nullopt;
  // The command name (field 2) may hold spaces: count fields after its ')'.
  const size_t close = line.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

std::map<std::string, double> counterDelta(const v1::DeviceHealth& a, const v1::DeviceHealth& b) {
  std::map<std::string, double> d;
  for (const auto& [name, value] : b.counters()) {
    const auto it = a.counters().find(name);
    d[name] = static_cast<double>(value) - (it == a.counters().end() ? 0.0 : static_cast<double>(it->second));
  }
  return d;
}

}  // namespace paonav::latency
