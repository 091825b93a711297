#pragma once
// Per-device clock offset from probe/echo pairs over the command channel
// (DESIGN §3 "Time"): the host stamps a probe when it leaves (hostSend) and
// when the echo comes back (hostReceive); the device stamps it with its own
// CLOCK_MONOTONIC (deviceTime) when it answers. Assuming a symmetric path,
//   offset = deviceTime - (hostSend + hostReceive) / 2,   device = host + offset,
// and the error is bounded by half the round-trip time. Queueing only ever
// adds delay, so the probe with the smallest RTT in a sliding window is the
// best estimate (minimum-RTT filter, as NTP's clock filter does).
//
// The device writes the echo's time, so one echo can lie (a clock glitch,
// a device that answers from a stale register). An honest probe's interval
// [offset - rtt/2, offset + rtt/2] contains the true offset, so honest
// probes' intervals overlap; the minimum-RTT probe is taken only among the
// largest group of probes that agree with each other (within slack and the
// clocks' drift between them). One bad echo, however short its round trip,
// agrees with nobody and is never the estimate; a real clock step wins once
// its probes outnumber the older ones in the window.
//
// A device restart (a new session id in its headers) starts a new clock, so
// the window is reset.

#include <cstdint>
#include <deque>
#include <optional>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"

namespace paonav::host {

struct ClockOffsetOptions {
  size_t window = 32;          // probes kept
  double maxRttS = 0.5;        // probes with a longer round trip are rejected
  // Two probes agree when their offsets differ by at most half of each RTT,
  // plus this slack, plus driftPpm of the time between them.
  double agreementSlackMs = 1.0;
  double driftPpm = 200.0;     // crystal oscillators: tens of ppm each
};

struct ClockProbe {
  TimeNs hostSend = 0;         // host CLOCK_MONOTONIC when the probe left, ns
  TimeNs deviceTime = 0;       // device CLOCK_MONOTONIC in the echo, ns
  TimeNs hostReceive = 0;      // host CLOCK_MONOTONIC when the echo arrived, ns
};

struct ClockOffsetEstimate {
  TimeNs offsetNs = 0;         // device - host, ns
  TimeNs uncertaintyNs = 0;    // half the minimum RTT, ns
  TimeNs minRttNs = 0;
  size_t probes = 0;           // in the window
  size_t disagreeing = 0;      // probes in the window that disagree with the estimate's group
};

class ClockOffsetEstimator {
 public:
  explicit ClockOffsetEstimator(const ClockOffsetOptions& options = {});

  // Adds one probe from the device with that session id. A session id that
  // differs from the previous one resets the window first. Errors (state
  // unchanged): kInvalidArgument when hostReceive < hostSend, kOutOfRange
  // when the RTT exceeds maxRttS.
  Status addProbe(uint64_t sessionId, const ClockProbe& probe);

  bool valid() const { return !probes_.empty(); }
  std::optional<ClockOffsetEstimate> estimate() const { return estimate_; }
  // Device ns -> host ns; kPrecondition before the first probe.
  Result<TimeNs> toHost(TimeNs deviceNs) const;
  Result<TimeNs> toDevice(TimeNs hostNs) const;
  uint64_t sessionId() const { return sessionId_; }
  uint64_t resets() const { return resets_; }
  void reset();

 private:
  struct Sample {
    TimeNs offset;
    TimeNs rtt;
    TimeNs hostSend;
  };
  bool agree(const Sample& a, const Sample& b) const;
  void update();
  ClockOffsetOptions options_;
  std::deque<Sample> probes_;
  std::optional<ClockOffsetEstimate> estimate_;
  uint64_t sessionId_ = 0;
  bool haveSession_ = false;
  uint64_t resets_ = 0;
};

}  // namespace paonav::host
