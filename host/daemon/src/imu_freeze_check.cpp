#include "paonav/daemon/imu_freeze_check.h"

#include <sstream>

namespace paonav::daemon {
namespace {

// A run shorter than this many repeats is not called frozen even over a full
// window (a device sending at a few Hz repeats by chance more often).
constexpr size_t kMinRepeats = 5;

bool sameSample(const Quat& q, const Vec3& w, const std::optional<Vec3>& g, const Quat& q0, const Vec3& w0,
                const std::optional<Vec3>& g0) {
  return q.coeffs() == q0.coeffs() && w == w0 && g.has_value() == g0.has_value() && (!g || *g == *g0);
}

}  // namespace

void ImuFreezeCheck::reset() {
  window_.clear();
  repeatsSince_ = -1;
  repeats_ = 0;
  reason_.clear();
}

void ImuFreezeCheck::add(TimeNs t, const Quat& qRI, const Vec3& rateI, const std::optional<Vec3>& gravityI) {
  const TimeNs windowNs = msToNs(options_.windowMs);
  // Increments cannot be composed across a gap (or a step back): start over.
  if (!window_.empty() && (t <= window_.back().t || t - window_.back().t > windowNs / 2)) reset();
  if (!window_.empty()) {
    const Sample& last = window_.back();
    if (sameSample(qRI, rateI, gravityI, last.q, last.w, last.g)) {
      if (repeatsSince_ < 0) repeatsSince_ = last.t;
      ++repeats_;
    } else {
      repeatsSince_ = -1;
      repeats_ = 0;
    }
  }
  window_.push_back({t, qRI.normalized(), rateI, gravityI});
  // Keep the newest sample at or before t - window as the window's start.
  while (window_.size() >= 2 && window_[1].t <= t - windowNs) window_.pop_front();
  evaluate();
}

void ImuFreezeCheck::evaluate() {
  reason_.clear();
  const TimeNs windowNs = msToNs(options_.windowMs);
  const Sample& first = window_.front();
  const Sample& last = window_.back();
  std::ostringstream m;
  m.precision(3);
  if (repeatsSince_ >= 0 && repeats_ >= kMinRepeats && last.t - repeatsSince_ >= windowNs) {
    m << "marker IMU frozen: the same sample (orientation, rate" << (last.g ? ", gravity" : "") << ") repeated "
      << repeats_ << " times over " << nsToSec(last.t - repeatsSince_) << " s";
    reason_ = m.str();
    return;
  }
  const TimeNs span = last.t - first.t;
  if (span < windowNs) return;
  // What the gyro says R_R_I turned over the window (body-frame increments,
  // trapezoidal rate) against what the quaternion shows.
  Quat predicted = Quat::Identity();
  for (size_t i = 1; i < window_.size(); ++i) {
    const double dt = nsToSec(window_[i].t - window_[i - 1].t);
    predicted = predicted * expQuat(0.5 * (window_[i - 1].w + window_[i].w) * dt);
  }
  const double gyroDeg = rad2deg(angleOf(predicted));
  const double shownDeg = rad2deg(angleBetween(first.q, last.q));
  if (gyroDeg >= options_.minRateDegS * nsToSec(span) && shownDeg < kFollowFraction * gyroDeg + options_.resolutionDeg) {
    m << "marker IMU orientation frozen: it turned " << shownDeg << " deg in " << nsToSec(span) << " s while its gyro turned "
      << gyroDeg << " deg";
    reason_ = m.str();
  }
}

}  // namespace paonav::daemon
