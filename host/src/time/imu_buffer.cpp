#include "paonav/host/time/imu_buffer.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace paonav::host {

Status validateImuMeasurement(const ImuMeasurement& m, double unitTolerance) {
  const Quat& q = m.qRI;
  if (!std::isfinite(q.w()) || !std::isfinite(q.x()) || !std::isfinite(q.y()) || !std::isfinite(q.z()))
    return Error(ErrorCode::kInvalidArgument, "IMU quaternion R_R_I is not finite");
  const double n = q.norm();
  if (std::abs(n - 1.0) > unitTolerance)
    return Error(ErrorCode::kInvalidArgument,
                 "IMU quaternion R_R_I is not unit (norm " + std::to_string(n) + ")");
  if (!m.angularRateI.allFinite())
    return Error(ErrorCode::kInvalidArgument, "IMU angular rate is not finite");
  for (int c : {m.calibSys, m.calibGyro, m.calibAccel, m.calibMag})
    if (c < 0 || c > 3)
      return Error(ErrorCode::kInvalidArgument, "IMU CALIB_STAT value " + std::to_string(c) + " outside 0..3");
  return okStatus();
}

ImuBuffer::ImuBuffer(const ImuBufferOptions& options) : options_(options) {
  options_.capacity = std::max<size_t>(options_.capacity, 2);
}

Status ImuBuffer::push(const ImuMeasurement& m) {
  if (Status s = validateImuMeasurement(m, options_.unitTolerance); !s.ok()) {
    ++counters_.invalid;
    return s;
  }
  if (!samples_.empty()) {
    const TimeNs last = samples_.back().t;
    if (m.t == last) {
      ++counters_.duplicate;
      return Error(ErrorCode::kOutOfRange, "duplicate IMU sample at t=" + std::to_string(m.t) + " ns");
    }
    if (m.t < last) {
      ++counters_.outOfOrder;
      return Error(ErrorCode::kOutOfRange, "IMU sample out of order: t=" + std::to_string(m.t) +
                                               " ns is " + std::to_string(nsToMs(last - m.t)) +
                                               " ms before the newest");
    }
  }
  ImuMeasurement copy = m;
  copy.qRI.normalize();
  if (!samples_.empty()) copy.qRI = alignSign(copy.qRI, samples_.back().qRI);
  samples_.push_back(copy);
  while (samples_.size() > options_.capacity) samples_.pop_front();
  ++counters_.accepted;
  return okStatus();
}

long ImuBuffer::indexAtOrBefore(TimeNs t) const {
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t,
                             [](TimeNs v, const ImuMeasurement& s) { return v < s.t; });
  return static_cast<long>(it - samples_.begin()) - 1;
}

std::optional<ImuMeasurement> ImuBuffer::sampleAt(TimeNs t) const {
  if (samples_.empty()) return std::nullopt;
  const long i = indexAtOrBefore(t);
  if (i < 0) return std::nullopt;
  const ImuMeasurement& a = samples_[static_cast<size_t>(i)];
  if (a.t == t) return a;
  if (static_cast<size_t>(i) + 1 == samples_.size()) {
    const double dt = nsToSec(t - a.t);
    if (dt > options_.maxExtrapolationS) return std::nullopt;
    ImuMeasurement out = a;
    out.t = t;
    out.qRI = (a.qRI * expQuat(a.angularRateI * dt)).normalized();
    return out;
  }
  const ImuMeasurement& b = samples_[static_cast<size_t>(i) + 1];
  if (nsToSec(b.t - a.t) > options_.maxGapS) return std::nullopt;
  const double s = static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  ImuMeasurement out;
  out.t = t;
  out.qRI = slerp(a.qRI, b.qRI, s).normalized();
  out.angularRateI = (1.0 - s) * a.angularRateI + s * b.angularRateI;
  out.calibSys = std::min(a.calibSys, b.calibSys);
  out.calibGyro = std::min(a.calibGyro, b.calibGyro);
  out.calibAccel = std::min(a.calibAccel, b.calibAccel);
  out.calibMag = std::min(a.calibMag, b.calibMag);
  return out;
}

std::optional<Quat> ImuBuffer::at(TimeNs t) const {
  auto s = sampleAt(t);
  if (!s) return std::nullopt;
  return s->qRI;
}

std::vector<ImuMeasurement> ImuBuffer::window(TimeNs from, TimeNs to) const {
  std::vector<ImuMeasurement> out;
  auto it = std::lower_bound(samples_.begin(), samples_.end(), from,
                             [](const ImuMeasurement& s, TimeNs v) { return s.t < v; });
  for (; it != samples_.end() && it->t <= to; ++it) out.push_back(*it);
  return out;
}

std::optional<double> ImuBuffer::motionDeg(TimeNs t, double windowS) const {
  const std::vector<ImuMeasurement> w = window(t - secToNs(windowS), t);
  if (w.size() < 2) return std::nullopt;
  // Exact largest pairwise angle; the windows are ~100-200 samples, so the
  // quadratic loop costs microseconds and avoids an approximate bound.
  double maxAbsDot = 1.0;
  for (size_t i = 0; i < w.size(); ++i)
    for (size_t j = i + 1; j < w.size(); ++j)
      maxAbsDot = std::min(maxAbsDot, std::abs(w[i].qRI.dot(w[j].qRI)));
  return rad2deg(2.0 * std::acos(std::clamp(maxAbsDot, 0.0, 1.0)));
}

}  // namespace paonav::host
