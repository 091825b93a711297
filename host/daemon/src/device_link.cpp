#include "paonav/daemon/device_link.h"

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <limits>

namespace paonav::daemon {
namespace {

std::string secondsText(TimeNs ns) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.3g s", std::abs(nsToSec(ns)));
  return b;
}

}  // namespace

LinkVerdict DeviceLink::checkIdentity(const v1::Header& header, Admission* a) {
  if (haveSession_ && header.session_id() == sessionId_ && header.device_id() == deviceId_) return LinkVerdict::kAccepted;
  const bool idChanged = header.device_id() != deviceId_;
  if (haveSession_ && pinned_ && (idChanged || !authenticated_)) {
    const std::string what = idChanged ? "device id changed from '" + deviceId_ + "' to '" + header.device_id() + "'"
                                       : "session changed from " + std::to_string(sessionId_) + " to " +
                                             std::to_string(header.session_id());
    if (alarm_.empty()) {
      alarm_ = name_ + ": " + what + " during tracking";
      ++identityAlarms_;
    }
    a->verdict = LinkVerdict::kIdentityChanged;
    a->reason = what;
    a->eventKind = idChanged ? "device_id_changed" : "session_changed";
    return a->verdict;
  }
  // A new session is a restart, not a rewind: forget the sequence history.
  LinkVerdict v = LinkVerdict::kAccepted;
  if (haveSession_) {
    ++restarts_;
    // The refusals of the previous session say nothing about this one (a
    // restarted device would otherwise wait out its predecessor's garbage).
    recent_.clear();
    recentRejected_ = 0;
    v = LinkVerdict::kRestarted;
    a->eventKind = "device_restart";
    a->reason = "device '" + header.device_id() + "' session " + std::to_string(header.session_id()) +
                " replaces '" + deviceId_ + "' session " + std::to_string(sessionId_);
  }
  haveSession_ = true;
  sessionId_ = header.session_id();
  deviceId_ = header.device_id();
  lastSequence_.clear();
  jumpCandidate_.clear();
  return v;
}

LinkVerdict DeviceLink::observe(const std::string& topic, const v1::Header& header, TimeNs now, bool dataTopic) {
  // Only data samples may introduce a new session: a health or command
  // message of another identity waits until the data says the device restarted.
  if (!dataTopic && haveSession_ && (header.session_id() != sessionId_ || header.device_id() != deviceId_)) {
    ++rejected_;
    return LinkVerdict::kRejected;
  }
  Admission a;
  const LinkVerdict id = checkIdentity(header, &a);
  if (id == LinkVerdict::kIdentityChanged) {
    ++rejected_;
    return id;
  }
  auto it = lastSequence_.find(topic);
  if (it != lastSequence_.end()) {
    if (header.sequence() <= it->second) {
      ++rejected_;
      return LinkVerdict::kRejected;
    }
    dropped_ += header.sequence() - it->second - 1;
    it->second = header.sequence();
  } else {
    lastSequence_.emplace(topic, header.sequence());
  }
  ++messages_;
  if (dataTopic) lastData_ = now;
  return id;
}

void DeviceLink::refuse(Admission* a, std::string reason, std::string kind) {
  a->verdict = LinkVerdict::kRejected;
  a->reason = std::move(reason);
  a->eventKind = std::move(kind);
  reject(a->reason);
}

Admission DeviceLink::admit(const std::string& topic, const v1::Header& header, TimeNs hostCapture, TimeNs now) {
  Admission a;
  // Time first: a sample from the future must not even move the sequence.
  // Computed without overflow: a capture time near the int64 limits would
  // otherwise wrap into the window.
  TimeNs ahead = 0;
  if (__builtin_sub_overflow(hostCapture, now, &ahead) || ahead > policy_.maxFutureNs) {
    ++timeRejected_;
    refuse(&a, hostCapture > now ? "capture time " + secondsText(ahead) + " in the future" : "capture time out of range",
           "timestamp_rejected");
    return a;
  }
  if (ahead < -policy_.maxAgeNs) {
    // Late, not wrong (a slow loop, a paused device): it counts towards the
    // run but not as a rejected message.
    ++timeRejected_;
    a.verdict = LinkVerdict::kRejected;
    a.reason = "capture time " + secondsText(ahead) + " in the past";
    a.eventKind = "timestamp_rejected";
    ++rejectedRun_;
    countRecent(true);
    lastRejectReason_ = a.reason;
    return a;
  }
  const LinkVerdict id = checkIdentity(header, &a);
  if (id == LinkVerdict::kIdentityChanged) {
    reject(name_ + " " + a.reason);
    return a;
  }
  auto it = lastSequence_.find(topic);
  if (it != lastSequence_.end()) {
    const uint64_t seq = header.sequence(), last = it->second;
    if (seq <= last) {
      refuse(&a, seq == last ? "duplicate sequence " + std::to_string(seq)
                             : "sequence " + std::to_string(seq) + " before " + std::to_string(last),
             "sequence_rewind");
      return a;
    }
    if (seq - last > policy_.maxSequenceJump) {
      // One wild sequence is refused; a device that really skipped goes on
      // from there, and the sample after it re-synchronises the link.
      auto c = jumpCandidate_.find(topic);
      if (c == jumpCandidate_.end() || seq != c->second + 1) {
        jumpCandidate_[topic] = seq;
        ++sequenceJumps_;
        refuse(&a, "sequence jumped by " + std::to_string(seq - last), "sequence_jump");
        return a;
      }
    }
    jumpCandidate_.erase(topic);
    dropped_ += seq - last - 1;
    it->second = seq;
  } else {
    lastSequence_.emplace(topic, header.sequence());
  }
  ++messages_;
  a.verdict = id;
  return a;
}

void DeviceLink::accepted(TimeNs now) {
  lastData_ = now;
  rejectedRun_ = 0;
  countRecent(false);
  // Only a completed handshake delivers a sample.
  dataProblem_.clear();
}

void DeviceLink::reject(const std::string& reason) {
  ++rejected_;
  ++rejectedRun_;
  countRecent(true);
  lastRejectReason_ = reason;
}

void DeviceLink::countRecent(bool rejected) {
  if (policy_.rejectWindow <= 0) return;
  recent_.push_back(rejected);
  recentRejected_ += rejected ? 1 : 0;
  while (recent_.size() > static_cast<size_t>(policy_.rejectWindow)) {
    recentRejected_ -= recent_.front() ? 1 : 0;
    recent_.pop_front();
  }
}

int DeviceLink::rejectedRecentlyLimit() const {
  if (policy_.rejectWindow <= 0) return std::numeric_limits<int>::max();
  // At least one: a share so small that it rounds to none must not flag every rejection.
  return std::max(1, static_cast<int>(std::ceil(policy_.rejectShare * policy_.rejectWindow - 1e-9)));
}

void DeviceLink::setTransportProblem(LinkSocket socket, std::string text) {
  (socket == LinkSocket::kData ? dataProblem_ : controlProblem_) = std::move(text);
}

void DeviceLink::clearTransportProblem(LinkSocket socket) {
  (socket == LinkSocket::kData ? dataProblem_ : controlProblem_).clear();
}

void DeviceLink::unpin() {
  pinned_ = false;
  alarm_.clear();
}

std::string DeviceLink::rejectionText() const {
  const std::string last = lastRejectReason_.empty() ? "" : ": " + lastRejectReason_;
  if (rejectedInARow()) return name_ + ": " + std::to_string(rejectedRun_) + " samples in a row rejected" + last;
  return name_ + ": " + std::to_string(recentRejected_) + " of the last " + std::to_string(recent_.size()) +
         " samples rejected (limit " + std::to_string(rejectedRecentlyLimit()) + ")" + last;
}

void DeviceLink::setHealth(const v1::DeviceHealth& health, TimeNs now) {
  healthLevel_ = health.level();
  healthMessage_ = health.message();
  healthState_ = health.state();
  lastHealth_ = now;
}

void DeviceLink::fill(v1::LinkStatus* out, TimeNs now, TimeNs staleTimeout) const {
  out->set_device_id(deviceId_);
  out->set_connected(!stale(now, staleTimeout) && alarm_.empty());
  out->set_last_message_age_ms(lastDataAgeMs(now));
  out->set_messages(messages_);
  out->set_dropped(dropped_);
  out->set_rejected(rejected_);
  out->set_health_level(static_cast<uint32_t>(healthLevel_));
  out->set_alarm(alarm_);
  out->set_rejected_in_a_row(static_cast<uint64_t>(rejectedRun_));
}

bool EventLimiter::allow(const std::string& kind, TimeNs now, uint64_t* suppressed) {
  Slot& s = slots_[kind];
  if (s.last >= 0 && now - s.last < period_) {
    ++s.held;
    return false;
  }
  *suppressed = s.held;
  s.held = 0;
  s.last = now;
  return true;
}

}  // namespace paonav::daemon
