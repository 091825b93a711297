#include "paonav/host/time/clock_offset.h"

#include <algorithm>
#include <string>

namespace paonav::host {

ClockOffsetEstimator::ClockOffsetEstimator(const ClockOffsetOptions& options) : options_(options) {
  options_.window = std::max<size_t>(options_.window, 1);
}

void ClockOffsetEstimator::reset() {
  probes_.clear();
  haveSession_ = false;
}

Status ClockOffsetEstimator::addProbe(uint64_t sessionId, const ClockProbe& p) {
  const TimeNs rtt = p.hostReceive - p.hostSend;
  if (rtt < 0)
    return Error(ErrorCode::kInvalidArgument, "clock probe echo arrived before it was sent (rtt " +
                                                  std::to_string(nsToMs(rtt)) + " ms)");
  if (nsToSec(rtt) > options_.maxRttS)
    return Error(ErrorCode::kOutOfRange, "clock probe round trip " + std::to_string(nsToMs(rtt)) +
                                             " ms exceeds " + std::to_string(options_.maxRttS * 1e3) + " ms");
  if (haveSession_ && sessionId != sessionId_) {
    probes_.clear();
    ++resets_;
  }
  sessionId_ = sessionId;
  haveSession_ = true;
  // Midpoint without overflow: hostSend + rtt / 2.
  probes_.push_back({p.deviceTime - (p.hostSend + rtt / 2), rtt});
  while (probes_.size() > options_.window) probes_.pop_front();
  return okStatus();
}

std::optional<ClockOffsetEstimate> ClockOffsetEstimator::estimate() const {
  if (probes_.empty()) return std::nullopt;
  auto best = std::min_element(probes_.begin(), probes_.end(),
                               [](const Sample& a, const Sample& b) { return a.rtt < b.rtt; });
  return ClockOffsetEstimate{best->offset, best->rtt / 2, best->rtt, probes_.size()};
}

Result<TimeNs> ClockOffsetEstimator::toHost(TimeNs deviceNs) const {
  auto e = estimate();
  if (!e) return Error(ErrorCode::kPrecondition, "no clock probe answered yet: device time cannot be converted");
  return deviceNs - e->offsetNs;
}

Result<TimeNs> ClockOffsetEstimator::toDevice(TimeNs hostNs) const {
  auto e = estimate();
  if (!e) return Error(ErrorCode::kPrecondition, "no clock probe answered yet: host time cannot be converted");
  return hostNs + e->offsetNs;
}

}  // namespace paonav::host
