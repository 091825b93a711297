#include "paonav/common/clock.h"

#include <cerrno>
#include <ctime>

namespace paonav {

TimeNs MonotonicClock::now() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}

void MonotonicClock::sleepUntil(TimeNs t) const {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / kNsPerSec);
  ts.tv_nsec = static_cast<long>(t % kNsPerSec);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

const MonotonicClock& MonotonicClock::instance() {
  static const MonotonicClock clock;
  return clock;
}

void ManualClock::sleepUntil(TimeNs t) const {
  TimeNs cur = t_.load();
  while (cur < t && !t_.compare_exchange_weak(cur, t)) {
  }
}

int64_t unixSeconds() { return static_cast<int64_t>(std::time(nullptr)); }

}  // namespace paonav
