#pragma once
// Device-to-host clock offsets (DESIGN §3 "Time"). A ClockProber thread per
// device sends paonav.v1.ClockProbe on the device's control REP socket and
// feeds the echoes to the host core's min-RTT ClockOffsetEstimator: of the
// recent probes, the one with the smallest round trip gives the offset, half
// its round trip the uncertainty; an echo that disagrees with the others is
// never used (clock_offset.h). Until the first echo arrives (or when the
// device has no control socket) a one-way bound from the data stream stands
// in: (device publish time - host receive time) is the offset minus the
// transit time, so a high order statistic of it over the last few seconds
// is the offset minus the shortest transit. Not the maximum, and not kept
// forever: one message with a far-future publish time would otherwise set
// the offset for good (every later sample looking old, or the capture-time
// window shifted). The rank-th largest over oneWayWindow ignores up to
// rank - 1 wild publish times, and whatever gets in leaves with the window.
//
// Every step of the estimate larger than reportStep (and every change of
// its source) is queued for the daemon to log and audit (takeChange).
//
// offset = device clock - host clock, so host time = device time - offset.

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/socket_monitor.h"
#include "paonav/common/transport.h"
#include "paonav/host/time/clock_offset.h"

namespace paonav::daemon {

struct ClockEstimate {
  bool valid = false;
  bool fromProbes = false;   // false: one-way bound from the data stream
  TimeNs offsetNs = 0;       // device - host
  TimeNs uncertaintyNs = 0;  // half the round trip of the probe used
  uint64_t probes = 0, timeouts = 0;
  uint64_t disagreeingProbes = 0;  // probes in the window that disagree with the estimate
};

struct ClockSyncOptions {
  TimeNs oneWayWindow = 2 * kNsPerSec;  // one-way observations kept, by host receive time
  size_t oneWayRank = 3;                // the estimate is the rank-th largest bound in the window
  size_t oneWayMaxKept = 4096;          // a flood cannot grow the window without limit
  // Steps of the estimate at least this large are reported: above the one-way
  // bound's jitter on a loaded host (its transit varies by ~10 ms), well below
  // what moves a capture time out of its window (input.max_future_ms).
  TimeNs reportStep = 25 * kNsPerMs;
};

// A step of the offset estimate worth telling someone about.
struct ClockChange {
  bool wasValid = false;
  TimeNs fromNs = 0, toNs = 0;       // offsets, device - host
  bool fromProbes = false, toProbes = false;
  std::string describe() const;      // "offset +3.2 ms (clock probes) -> +803.0 ms (one-way bound)"
};

// Thread-safe: the prober thread adds probes, the loop reads estimates.
class ClockSync {
 public:
  explicit ClockSync(ClockSyncOptions options = {}) : options_(options) {}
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
  // The estimate compared with the one this last returned, across resets:
  // the first valid one, then a step of at least reportStep or another
  // source, each once.
  std::optional<ClockChange> takeChange();
  uint64_t steps() const;  // steps of at least reportStep reported so far
  const ClockSyncOptions& options() const { return options_; }

 private:
  ClockEstimate estimateLocked() const;
  void updateOneWayLocked();

  ClockSyncOptions options_;
  mutable std::mutex mutex_;
  host::ClockOffsetEstimator estimator_;
  struct OneWay {
    TimeNs receive;
    TimeNs bound;
  };
  std::deque<OneWay> oneWay_;
  bool haveOneWay_ = false;
  TimeNs oneWayBound_ = 0;
  uint64_t probeCount_ = 0, timeoutCount_ = 0;
  ClockEstimate reported_;
  uint64_t steps_ = 0;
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
// destruction. The REQ socket is monitored (socket_monitor.h): its events
// (a failed handshake: a rogue on the device's control port) are queued for
// the daemon's loop, which takes them with takeEvents().
class ClockProber {
 public:
  // options: the REQ socket's (CURVE client pinned to the device's key, or plaintext).
  ClockProber(std::string endpoint, ProbeInbox* inbox, double periodMs, double timeoutMs, SocketOptions options = {});
  ~ClockProber();
  ClockProber(const ClockProber&) = delete;
  ClockProber& operator=(const ClockProber&) = delete;
  // The socket events since the last call (at most kMaxEvents are kept;
  // the number dropped is added to *dropped).
  std::vector<SocketEvent> takeEvents(uint64_t* dropped = nullptr);

 private:
  static constexpr size_t kMaxEvents = 256;
  void run();
  void keep(std::vector<SocketEvent> events);
  std::mutex eventsMutex_;
  std::vector<SocketEvent> events_;
  uint64_t eventsDropped_ = 0;
  std::string endpoint_;
  SocketOptions options_;
  ProbeInbox* inbox_;
  double periodMs_, timeoutMs_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace paonav::daemon
