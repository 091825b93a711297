#pragma once
// Whether the marker's IMU is frozen (DESIGN §7: frozen input is not live):
// its fusion output stops following its own gyro, or the chip repeats its
// whole last sample. Two tests over the last `windowMs` of accepted samples:
//
// - Orientation against gyro. The gyro's increments, composed over the
//   window, predict how far R_R_I turned; a quaternion that turned less than
//   kFollowFraction of that (plus the sensor's resolution) while the gyro
//   says it turned at least minRateDegS * window is frozen, whatever tiny
//   changes it shows. Comparing the net turns (not the integral of |w|)
//   keeps a fragment that moves back and forth within the window from
//   looking frozen.
// - Repeats. A real gyro is noisy: the BNO055's ~0.1 deg/s rms at 1/16 deg/s
//   per LSB is ~1.6 LSB, so two readings of one axis agree with a
//   probability of roughly 0.2 and all three axes with roughly 1e-2. A whole
//   sample (quaternion, rate and gravity) repeated bit for bit for the whole
//   window (30 samples at 100 Hz: ~1e-60 for a working chip) is a hung chip
//   or a replayed register block, even when the gyro reads zero.
//
// Plain values with explicit times: no clock, no sockets.

#include <deque>
#include <optional>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/rotation.h"

namespace paonav::daemon {

struct ImuFreezeOptions {
  double windowMs = 300.0;     // [input] frozen_timeout_ms
  double minRateDegS = 3.0;    // [input] frozen_min_rate_deg_s
  // The BNO055's quaternion LSB is 2^-14: a rotation of 2 * 2^-14 rad
  // (0.007 deg) is the smallest change it can report; twice that is noise.
  double resolutionDeg = 0.014;
};

class ImuFreezeCheck {
 public:
  // A turn of the quaternion smaller than this fraction of the gyro's is
  // not following the gyro (the fusion lags the gyro by a few ms, never by
  // 90 % of a 300 ms window).
  static constexpr double kFollowFraction = 0.1;

  explicit ImuFreezeCheck(ImuFreezeOptions options) : options_(options) {}

  // An accepted sample: host time t (ns, increasing), R_R_I, the gyro rate
  // in I (rad/s) and the gravity vector in I when the device sends one.
  void add(TimeNs t, const Quat& qRI, const Vec3& rateI, const std::optional<Vec3>& gravityI);
  // Forget the history (a new fusion epoch, a restarted device).
  void reset();

  bool frozen() const { return !reason_.empty(); }
  // Why it is frozen, for the nav reason; empty when not frozen.
  const std::string& reason() const { return reason_; }

 private:
  struct Sample {
    TimeNs t;
    Quat q;
    Vec3 w;
    std::optional<Vec3> g;
  };
  void evaluate();

  ImuFreezeOptions options_;
  std::deque<Sample> window_;
  TimeNs repeatsSince_ = -1;  // time of the first of the current run of identical samples
  size_t repeats_ = 0;        // samples in that run after the first
  std::string reason_;
};

}  // namespace paonav::daemon
