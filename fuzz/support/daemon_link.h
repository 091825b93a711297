#pragma once
// The policy paonavd gives a device's link, from its configuration, for the
// targets that admit wire messages (camera frames, IMU samples). It mirrors
// the Daemon constructor (host/daemon/src/daemon.cpp), which keeps it
// private: a target with another policy would fuzz limits paonavd never has.
#include "paonav/common/clock.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/device_link.h"

namespace paonav::fuzz {

inline daemon::LinkPolicy daemonLinkPolicy(const daemon::DaemonConfig& c, double maxAgeMs) {
  daemon::LinkPolicy p;
  p.maxFutureNs = msToNs(c.maxFutureMs);
  p.maxSequenceJump = static_cast<uint64_t>(c.maxSequenceJump);
  p.rejectRun = c.rejectRun;
  p.rejectWindow = c.rejectWindow;
  p.rejectShare = c.rejectShare;
  p.maxAgeNs = msToNs(maxAgeMs);
  return p;
}

}  // namespace paonav::fuzz
