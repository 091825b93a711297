#pragma once
// The host's view of one device stream (tracker or marker): who is talking
// (device id, session), whether it is alive (last data message on the host
// clock), what was lost (sequence gaps) or refused (malformed, oversized, out
// of order, duplicate), and its last reported health. Pure bookkeeping on
// explicit host times: the daemon's loop feeds it, tests drive it directly.

#include <cstdint>
#include <map>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/v1/header.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::daemon {

enum class LinkVerdict {
  kAccepted,
  kRestarted,   // accepted; the device started a new session (sequence and clock re-synchronise)
  kRejected,    // out of order or duplicate within the session: not used
};

class DeviceLink {
 public:
  explicit DeviceLink(std::string name) : name_(std::move(name)) {}

  // A parsed message on `topic` received at host time `now`. Data topics
  // (frames, imu) refresh liveness; others (health, command) do not, so a
  // device that only sends health still goes stale.
  LinkVerdict observe(const std::string& topic, const v1::Header& header, TimeNs now, bool dataTopic);
  // A message that failed to parse, was too large or had invalid content:
  // counted, never used, does not refresh liveness.
  void reject() { ++rejected_; }
  void setHealth(const v1::DeviceHealth& health, TimeNs now);

  const std::string& name() const { return name_; }
  const std::string& deviceId() const { return deviceId_; }
  uint64_t sessionId() const { return sessionId_; }
  bool everHeard() const { return lastData_ >= 0; }
  // No data message within timeout (or never).
  bool stale(TimeNs now, TimeNs timeout) const { return lastData_ < 0 || now - lastData_ > timeout; }
  double lastDataAgeMs(TimeNs now) const { return lastData_ < 0 ? -1.0 : nsToMs(now - lastData_); }
  v1::HealthLevel healthLevel() const { return healthLevel_; }
  const std::string& healthMessage() const { return healthMessage_; }
  const std::string& healthState() const { return healthState_; }
  uint64_t messages() const { return messages_; }
  uint64_t dropped() const { return dropped_; }
  uint64_t rejected() const { return rejected_; }
  uint64_t restarts() const { return restarts_; }

  void fill(v1::LinkStatus* out, TimeNs now, TimeNs staleTimeout) const;

 private:
  std::string name_;
  std::string deviceId_;
  uint64_t sessionId_ = 0;
  bool haveSession_ = false;
  std::map<std::string, uint64_t> lastSequence_;  // per topic within the session
  TimeNs lastData_ = -1;
  uint64_t messages_ = 0, dropped_ = 0, rejected_ = 0, restarts_ = 0;
  v1::HealthLevel healthLevel_ = v1::HEALTH_LEVEL_UNSPECIFIED;
  std::string healthMessage_, healthState_;
  TimeNs lastHealth_ = -1;
};

}  // namespace paonav::daemon
