#pragma once
// A bounded ring of fused IMU samples (R_R_I on the host clock) with slerp
// interpolation at arbitrary times: the host aligns every camera frame with
// the IMU at the frame's capture time (DESIGN §3 "Time").
//
// Samples must arrive with strictly increasing time. A sample at the same
// time as the newest one is a duplicate, one before it is out of order; both
// are rejected with an error and counted, as are non-finite or non-unit
// quaternions. A rejected sample never changes the buffer.

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"

namespace paonav::host {

// One fused BNO055 sample, already on the host clock.
struct ImuMeasurement {
  TimeNs t = 0;                 // host CLOCK_MONOTONIC, ns
  Quat qRI = Quat::Identity();  // R_R_I, unit
  Vec3 angularRateI = Vec3::Zero();  // rad/s, in I
  int calibSys = 0, calibGyro = 0, calibAccel = 0, calibMag = 0;  // CALIB_STAT 0..3
};

struct ImuBufferOptions {
  size_t capacity = 4096;          // samples kept (41 s at 100 Hz)
  double maxGapS = 0.1;            // no interpolation across a larger hole in the stream
  double maxExtrapolationS = 0.03; // beyond the newest sample, extrapolate with the rate this far
  double unitTolerance = 1e-2;     // | |q| - 1 | allowed (BNO055 quantises to 2^-14)
};

struct ImuBufferCounters {
  uint64_t accepted = 0;
  uint64_t outOfOrder = 0;
  uint64_t duplicate = 0;
  uint64_t invalid = 0;
};

class ImuBuffer {
 public:
  explicit ImuBuffer(const ImuBufferOptions& options = {});

  // Validates and appends. Errors (buffer unchanged, counted):
  // kInvalidArgument for NaN/Inf, non-unit quaternion or CALIB_STAT outside
  // 0..3; kOutOfRange for a time equal to (duplicate) or before (out of
  // order) the newest sample's.
  Status push(const ImuMeasurement& m);

  // R_R_I at host time t (ns): slerp between the bracketing samples, or a
  // short extrapolation past the newest one with its angular rate. nullopt
  // before the oldest sample, across a gap, or too far past the newest.
  std::optional<Quat> at(TimeNs t) const;
  // The whole sample at t (rate interpolated linearly, CALIB_STAT the worse
  // of the two neighbours).
  std::optional<ImuMeasurement> sampleAt(TimeNs t) const;

  // Largest rotation between any two samples within [t - windowS, t],
  // degrees; nullopt when the window holds fewer than two samples.
  std::optional<double> motionDeg(TimeNs t, double windowS) const;
  // Copies of the samples with from <= t <= to.
  std::vector<ImuMeasurement> window(TimeNs from, TimeNs to) const;

  bool empty() const { return samples_.empty(); }
  size_t size() const { return samples_.size(); }
  const ImuMeasurement* newest() const { return samples_.empty() ? nullptr : &samples_.back(); }
  const ImuMeasurement* oldest() const { return samples_.empty() ? nullptr : &samples_.front(); }
  const ImuBufferCounters& counters() const { return counters_; }
  const ImuBufferOptions& options() const { return options_; }
  // Forget the samples (a device restart); counters are kept.
  void clear() { samples_.clear(); }

 private:
  // Index of the last sample with time <= t, or -1.
  long indexAtOrBefore(TimeNs t) const;

  ImuBufferOptions options_;
  std::deque<ImuMeasurement> samples_;
  ImuBufferCounters counters_;
};

// Validates one measurement alone (finite, unit within tol, CALIB_STAT 0..3).
Status validateImuMeasurement(const ImuMeasurement& m, double unitTolerance = 1e-2);

}  // namespace paonav::host
