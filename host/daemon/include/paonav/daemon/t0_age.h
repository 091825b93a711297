#pragma once
// How old the running t0 reference is. Its record carries the wall-clock
// time it was taken (created_unix_s, so that a restart can date it), but the
// wall clock can be set back (an RTC set wrong, a bad NTP answer, an
// operator) and would then give an old t0 more life. The host's monotonic
// clock cannot go back: from the first host time seen after the t0 was taken
// (or restored) the age also runs on it, and the t0 is as old as the larger
// of the two says. A wall clock now before the t0's date (a negative wall
// age) thus counts for nothing while the monotonic age runs.

#include <algorithm>
#include <cstdint>

#include "paonav/common/clock.h"

namespace paonav::daemon {

class T0Age {
 public:
  // A t0 taken (or restored) with this created_unix_s; anchored on the
  // monotonic clock at the next observe().
  void start(int64_t createdUnixS) {
    createdUnixS_ = createdUnixS;
    anchorNs_ = -1;
  }
  // A host monotonic time t (ns) with the wall clock's unixNow: anchors
  // the monotonic age once, with the wall-clock age then (never below 0).
  void observe(TimeNs t, int64_t unixNow) {
    if (anchorNs_ >= 0) return;
    anchorNs_ = t;
    ageAtAnchorS_ = std::max<int64_t>(0, unixNow - createdUnixS_);
  }
  // Seconds: the larger of the wall-clock age and the monotonic one.
  int64_t ageS(TimeNs t, int64_t unixNow) const {
    const int64_t wall = unixNow - createdUnixS_;
    if (anchorNs_ < 0) return wall;
    const int64_t mono = ageAtAnchorS_ + std::max<TimeNs>(0, t - anchorNs_) / kNsPerSec;
    return std::max(wall, mono);
  }

 private:
  int64_t createdUnixS_ = 0;
  TimeNs anchorNs_ = -1;
  int64_t ageAtAnchorS_ = 0;
};

}  // namespace paonav::daemon
