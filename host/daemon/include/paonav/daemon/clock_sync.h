#pragma once
// Device-to-host clock offsets (DESIGN §3 "Time"). A ClockProber thread per
// device sends paonav.v1.ClockProbe on the device's control REP socket and
// feeds the echoes to the host core's min-RTT ClockOffsetEstimator: of the
// recent probes, the one with the smallest round trip gives the offset, half
// its round trip the uncertainty. Until the first echo arrives (or when the device has no
// control socket) a one-way bound from the data stream stands in: the
// largest (device publish time - host receive time) seen, which is the
// offset minus the smallest transit time.
//
// offset = device clock - host clock, so host time = device time - offset.

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/transport.h"
#include "paonav/host/time/clock_offset.h"

namespace paonav::daemon {

struct ClockEstimate {
  bool valid = false;
  bool fromProbes = false;   // false: one-way bound from the data stream
  TimeNs offsetNs = 0;       // device - host
  TimeNs uncertaintyNs = 0;  // half the round trip of the probe used
  uint64_t probes = 0, timeouts = 0;
};

// Thread-safe: the prober thread adds probes, the loop reads estimates.
class ClockSync {
 public:
  ClockSync() = default;
  // t1 host send, t2 device receive, t3 device send, t4 host receive (ns).
  // A different device session than the previous probes resets the window.
  void addProbe(TimeNs t1, TimeNs t2, TimeNs t3, TimeNs t4, uint64_t sessionId);
  void addTimeout();
  // One-way observation from a data message: device publish time, host receive time.
  void observeOneWay(TimeNs devicePublish, TimeNs hostReceive);
  // The device restarted: its clock and session are new.
  void reset();
  ClockEstimate estimate() const;
  TimeNs toHost(TimeNs deviceTime) const;

 private:
  mutable std::mutex mutex_;
  host::ClockOffsetEstimator estimator_;
  bool haveOneWay_ = false;
  TimeNs oneWay_ = 0;
  uint64_t probeCount_ = 0, timeoutCount_ = 0;
};

// One probe's outcome, as the prober measured it (t1..t4 as in addProbe).
struct ProbeResult {
  bool timeout = false;
  TimeNs t1 = 0, t2 = 0, t3 = 0, t4 = 0;
  uint64_t sessionId = 0;
};

// Where a prober thread leaves its results for the loop, which takes them at
// one point of its iteration: the offsets the processing sees change only
// there, so a recording of what was taken (and when) replays exactly.
class ProbeInbox {
 public:
  void push(const ProbeResult& r);
  std::vector<ProbeResult> take();

 private:
  std::mutex mutex_;
  std::vector<ProbeResult> results_;
};

// Applies a probe result the loop took from its inbox.
void applyProbe(ClockSync& sync, const ProbeResult& r);

// Probes one device's control socket every periodMs on its own thread (a
// REQ round trip must never stall the processing loop). Stops and joins on
// destruction.
class ClockProber {
 public:
  // options: the REQ socket's (CURVE client pinned to the device's key, or plaintext).
  ClockProber(std::string endpoint, ProbeInbox* inbox, double periodMs, double timeoutMs, SocketOptions options = {});
  ~ClockProber();
  ClockProber(const ClockProber&) = delete;
  ClockProber& operator=(const ClockProber&) = delete;

 private:
  void run();
  std::string endpoint_;
  SocketOptions options_;
  ProbeInbox* inbox_;
  double periodMs_, timeoutMs_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace paonav::daemon
