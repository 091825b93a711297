#include "paonav/host/time/clock_offset.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace paonav::host {

ClockOffsetEstimator::ClockOffsetEstimator(const ClockOffsetOptions& options) : options_(options) {
  options_.window = std::max<size_t>(options_.window, 1);
}

void ClockOffsetEstimator::reset() {
  probes_.clear();
  estimate_.reset();
  haveSession_ = false;
}

bool ClockOffsetEstimator::agree(const Sample& a, const Sample& b) const {
  const double apart = std::abs(static_cast<double>(a.offset - b.offset));
  const double span = std::abs(static_cast<double>(a.hostSend - b.hostSend));
  const double allowed = static_cast<double>(a.rtt) / 2 + static_cast<double>(b.rtt) / 2 +
                         options_.agreementSlackMs * 1e6 + options_.driftPpm * 1e-6 * span;
  return apart <= allowed;
}

void ClockOffsetEstimator::update() {
  if (probes_.empty()) {
    estimate_.reset();
    return;
  }
  // Group size of each probe (itself included); the estimate comes from the
  // largest group, a tie going to the older probes' group (a newcomer must
  // outnumber them to move the estimate). O(n^2) on a window of a few dozen
  // probes, once per probe.
  size_t bestGroup = 0;
  const Sample* best = nullptr;
  for (const Sample& a : probes_) {
    size_t group = 0;
    for (const Sample& b : probes_) group += agree(a, b) ? 1 : 0;
    if (group > bestGroup) {
      bestGroup = group;
      best = &a;
    }
  }
  // Among the probes that agree with the group's centre, the shortest round trip.
  const Sample* chosen = best;
  for (const Sample& b : probes_)
    if (agree(*best, b) && b.rtt < chosen->rtt) chosen = &b;
  size_t disagreeing = 0;
  for (const Sample& b : probes_) disagreeing += agree(*chosen, b) ? 0 : 1;
  estimate_ = ClockOffsetEstimate{chosen->offset, chosen->rtt / 2, chosen->rtt, probes_.size(), disagreeing};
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
  probes_.push_back({p.deviceTime - (p.hostSend + rtt / 2), rtt, p.hostSend});
  while (probes_.size() > options_.window) probes_.pop_front();
  update();
  return okStatus();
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
