#pragma once
// The host's view of one device stream (tracker or marker), and the one
// place where its input integrity is decided (DESIGN §7): who is talking
// (device id and session, pinned while tracking), whether its content is
// believable (capture time within a window around the host receive time,
// sequence in order and without wild jumps), whether it is alive (the last
// ACCEPTED data sample on the host clock: a message that arrives but is
// refused keeps nothing alive), and what was lost or refused. Pure
// bookkeeping on explicit host times: the daemon's loop feeds it, tests
// drive it directly.
//
// Data samples go through admit() (identity, sequence, time window), then
// the caller either accepted() them (the pipeline took them) or reject()s
// them with a reason. A run of rejections is a condition of its own: the
// link is not live and the reason names the last cause. So is a share of
// rejections over the last samples: one bad sample in two never makes a run,
// yet a stream where half the samples are refused is not one to trust (on a
// plaintext link the refused half may be the real device's, pushed out of
// sequence by an injector's). A new session starts with a clean window.
//
// A failed transport handshake on one of the device's sockets (a rogue
// server on its port, a device that refuses paonavd's key; from the socket
// monitor) is kept per socket and named while the link is down.

#include <cstdint>
#include <deque>
#include <map>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/v1/header.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::daemon {

enum class LinkVerdict {
  kAccepted,
  kRestarted,         // accepted; the device started a new session (sequence and clock re-synchronise)
  kRejected,          // out of order, duplicate, sequence jump or out of the time window: not used
  kIdentityChanged,   // another device id or session while pinned: an alarm, not used
};

struct LinkPolicy {
  TimeNs maxFutureNs = 100 * kNsPerMs;  // capture time may lead the host receive time by this much
  TimeNs maxAgeNs = 500 * kNsPerMs;     // ... and lag it by this much
  uint64_t maxSequenceJump = 1000;      // a larger forward jump within a session is refused once
  int rejectRun = 25;                   // this many data samples refused in a row: not live
  // ... or at least rejectShare of the last rejectWindow data samples refused.
  int rejectWindow = 50;
  double rejectShare = 0.2;
};

enum class LinkSocket { kData, kControl };

// The outcome of admit(): the verdict and, when not accepted, why.
struct Admission {
  LinkVerdict verdict = LinkVerdict::kAccepted;
  std::string reason;     // "capture time 3.2 s in the future", "sequence jumped by 5000"
  std::string eventKind;  // for the security log: timestamp_rejected, sequence_jump, ...
  bool accepted() const { return verdict == LinkVerdict::kAccepted || verdict == LinkVerdict::kRestarted; }
};

class DeviceLink {
 public:
  explicit DeviceLink(std::string name, LinkPolicy policy = {}) : name_(std::move(name)), policy_(policy) {}
  void setPolicy(const LinkPolicy& policy) { policy_ = policy; }
  const LinkPolicy& policy() const { return policy_; }

  // A parsed message on `topic` received at host time `now`: identity and
  // sequence only. Data topics refresh liveness here (kept for callers that
  // have no content check); the daemon's data path uses admit()/accepted().
  LinkVerdict observe(const std::string& topic, const v1::Header& header, TimeNs now, bool dataTopic);

  // A data sample whose capture time on the host clock is hostCapture:
  // identity (pinned or not), sequence, time window. Does not refresh
  // liveness; a refusal is counted in the rejection run.
  Admission admit(const std::string& topic, const v1::Header& header, TimeNs hostCapture, TimeNs now);
  // The sample admitted last was used: the link is alive, the run ends.
  void accepted(TimeNs now);
  // A message that failed to parse, was too large or had invalid content,
  // or a sample the pipeline refused: counted, never used, does not refresh
  // liveness. With a reason it counts towards the rejection run.
  void reject() { ++rejected_; }
  void reject(const std::string& reason);
  void setHealth(const v1::DeviceHealth& health, TimeNs now);

  // While pinned (tracking), another device id or session is an alarm
  // instead of a restart: its samples are refused and alarm() says why until
  // unpin() adopts whoever is talking then.
  void pin() { pinned_ = true; }
  // The header names another device or session than the link's (a restart
  // when not pinned: the caller re-learns the clock before admit()).
  bool isNewIdentity(const v1::Header& h) const {
    return haveSession_ && (h.session_id() != sessionId_ || h.device_id() != deviceId_);
  }
  void unpin();
  bool pinned() const { return pinned_; }
  // The transport authenticates the device (CURVE with its public key
  // pinned): only the holder of its secret key can open a new session, so a
  // new session with the same device id while pinned is the device
  // restarting (brown-out, watchdog), accepted as a restart; the caller
  // re-anchors what the restart invalidated. A new device id stays an alarm.
  void setAuthenticated(bool authenticated) { authenticated_ = authenticated; }
  // A new identity that is adopted as a restart (not pinned, or an
  // authenticated device's new session): the caller re-learns the clock.
  bool restartsWith(const v1::Header& h) const {
    return isNewIdentity(h) && (!pinned_ || (authenticated_ && h.device_id() == deviceId_));
  }
  const std::string& alarm() const { return alarm_; }

  const std::string& name() const { return name_; }
  const std::string& deviceId() const { return deviceId_; }
  uint64_t sessionId() const { return sessionId_; }
  bool everHeard() const { return lastData_ >= 0; }
  // No accepted data sample within timeout (or never).
  bool stale(TimeNs now, TimeNs timeout) const { return lastData_ < 0 || now - lastData_ > timeout; }
  double lastDataAgeMs(TimeNs now) const { return lastData_ < 0 ? -1.0 : nsToMs(now - lastData_); }
  // Data samples refused since the last accepted one, and the last reason.
  int rejectedRun() const { return rejectedRun_; }
  bool rejectedInARow() const { return rejectedRun_ >= policy_.rejectRun; }
  // Refused among the last rejectWindow data samples (accepted or refused).
  int rejectedRecently() const { return recentRejected_; }
  int rejectedRecentlyLimit() const;
  // A run, or too large a share of the recent samples.
  bool rejectedTooOften() const { return rejectedInARow() || recentRejected_ >= rejectedRecentlyLimit(); }
  const std::string& lastRejectReason() const { return lastRejectReason_; }
  // "marker: 25 samples in a row rejected: capture time 3.2 s in the future",
  // "marker: 25 of the last 50 samples rejected (limit 10): sequence 7 before 9"
  std::string rejectionText() const;

  // The socket monitor's word on one of the device's sockets: a failed
  // handshake ("handshake failed: server key does not match the pinned
  // key"), cleared by a successful one or an accepted sample (data socket).
  void setTransportProblem(LinkSocket socket, std::string text);
  void clearTransportProblem(LinkSocket socket);
  const std::string& transportProblem(LinkSocket socket) const {
    return socket == LinkSocket::kData ? dataProblem_ : controlProblem_;
  }
  v1::HealthLevel healthLevel() const { return healthLevel_; }
  const std::string& healthMessage() const { return healthMessage_; }
  const std::string& healthState() const { return healthState_; }
  uint64_t messages() const { return messages_; }
  uint64_t dropped() const { return dropped_; }
  uint64_t rejected() const { return rejected_; }
  uint64_t restarts() const { return restarts_; }
  uint64_t identityAlarms() const { return identityAlarms_; }
  uint64_t timeRejected() const { return timeRejected_; }
  uint64_t sequenceJumps() const { return sequenceJumps_; }

  void fill(v1::LinkStatus* out, TimeNs now, TimeNs staleTimeout) const;

 private:
  LinkVerdict checkIdentity(const v1::Header& header, Admission* a);
  void refuse(Admission* a, std::string reason, std::string kind);
  void countRecent(bool rejected);

  std::string name_;
  LinkPolicy policy_;
  std::string deviceId_;
  uint64_t sessionId_ = 0;
  bool haveSession_ = false;
  bool pinned_ = false;
  bool authenticated_ = false;
  std::string alarm_;
  std::map<std::string, uint64_t> lastSequence_;  // per topic within the session
  std::map<std::string, uint64_t> jumpCandidate_;  // a refused jump; continuing it re-synchronises
  TimeNs lastData_ = -1;
  int rejectedRun_ = 0;
  std::deque<bool> recent_;  // the last rejectWindow data samples: true = refused
  int recentRejected_ = 0;
  std::string lastRejectReason_;
  std::string dataProblem_, controlProblem_;
  uint64_t messages_ = 0, dropped_ = 0, rejected_ = 0, restarts_ = 0;
  uint64_t identityAlarms_ = 0, timeRejected_ = 0, sequenceJumps_ = 0;
  v1::HealthLevel healthLevel_ = v1::HEALTH_LEVEL_UNSPECIFIED;
  std::string healthMessage_, healthState_;
  TimeNs lastHealth_ = -1;
};

// At most one security event per kind and period; what was held back is
// counted and reported with the next one, so a flood cannot flood the log.
class EventLimiter {
 public:
  explicit EventLimiter(TimeNs period = kNsPerSec) : period_(period) {}
  // True when an event of `kind` may be written now; *suppressed is how many
  // were held back since the last one written.
  bool allow(const std::string& kind, TimeNs now, uint64_t* suppressed);

 private:
  struct Slot {
    TimeNs last = -1;
    uint64_t held = 0;
  };
  TimeNs period_;
  std::map<std::string, Slot> slots_;
};

}  // namespace paonav::daemon
