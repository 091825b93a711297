#pragma once
// Time in paonav is int64 nanoseconds of CLOCK_MONOTONIC on the device that
// measured it. Code that needs "now" takes a Clock so tests can drive time.

#include <atomic>
#include <cstdint>

namespace paonav {

using TimeNs = int64_t;

inline constexpr TimeNs kNsPerMs = 1'000'000;
inline constexpr TimeNs kNsPerSec = 1'000'000'000;
inline double nsToSec(TimeNs ns) { return static_cast<double>(ns) * 1e-9; }
inline double nsToMs(TimeNs ns) { return static_cast<double>(ns) * 1e-6; }
inline TimeNs secToNs(double s) { return static_cast<TimeNs>(s * 1e9); }
inline TimeNs msToNs(double ms) { return static_cast<TimeNs>(ms * 1e6); }

class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeNs now() const = 0;
  // Sleep until the clock reaches t (returns at once if already past).
  virtual void sleepUntil(TimeNs t) const = 0;
};

// CLOCK_MONOTONIC, the clock every device stamps with.
class MonotonicClock final : public Clock {
 public:
  TimeNs now() const override;
  void sleepUntil(TimeNs t) const override;
  static const MonotonicClock& instance();
};

// A clock that moves only when told to; sleepUntil advances it.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(TimeNs start = 0) : t_(start) {}
  TimeNs now() const override { return t_.load(); }
  void sleepUntil(TimeNs t) const override;
  void set(TimeNs t) { t_.store(t); }
  void advance(TimeNs dt) { t_.fetch_add(dt); }

 private:
  mutable std::atomic<TimeNs> t_;
};

// Wall-clock seconds since the Unix epoch, for file metadata only.
int64_t unixSeconds();

}  // namespace paonav
