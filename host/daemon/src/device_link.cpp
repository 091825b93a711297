#include "paonav/daemon/device_link.h"

namespace paonav::daemon {

LinkVerdict DeviceLink::observe(const std::string& topic, const v1::Header& header, TimeNs now, bool dataTopic) {
  LinkVerdict verdict = LinkVerdict::kAccepted;
  if (!haveSession_ || header.session_id() != sessionId_ || header.device_id() != deviceId_) {
    // A new session is a restart, not a rewind: forget the sequence history.
    if (haveSession_) {
      ++restarts_;
      verdict = LinkVerdict::kRestarted;
    }
    haveSession_ = true;
    sessionId_ = header.session_id();
    deviceId_ = header.device_id();
    lastSequence_.clear();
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
  return verdict;
}

void DeviceLink::setHealth(const v1::DeviceHealth& health, TimeNs now) {
  healthLevel_ = health.level();
  healthMessage_ = health.message();
  healthState_ = health.state();
  lastHealth_ = now;
}

void DeviceLink::fill(v1::LinkStatus* out, TimeNs now, TimeNs staleTimeout) const {
  out->set_device_id(deviceId_);
  out->set_connected(!stale(now, staleTimeout));
  out->set_last_message_age_ms(lastDataAgeMs(now));
  out->set_messages(messages_);
  out->set_dropped(dropped_);
  out->set_rejected(rejected_);
  out->set_health_level(static_cast<uint32_t>(healthLevel_));
}

}  // namespace paonav::daemon
