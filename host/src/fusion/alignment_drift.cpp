#include "alignment_drift.h"

#include <algorithm>
#include <cmath>

namespace paonav::host {
namespace {

// One stored alignment per quarter second: a 10 s window is 40 entries
// whatever the frame rate, and a drift is compared over every lag of it.
constexpr TimeNs kSpacingNs = kNsPerSec / 4;

}  // namespace

bool AlignmentDriftCheck::add(TimeNs t, const Quat& qCR, double sigmaRad) {
  while (!history_.empty() && (t - history_.front().t > windowNs_ || t < history_.front().t)) history_.pop_front();
  lastStatistic_ = 0.0;
  for (const Entry& e : history_) {
    const double dt = nsToSec(t - e.t);
    // What the model lets the true alignment move in dt, plus what the two
    // estimates may be off by.
    const double variance = randomWalkRad_ * randomWalkRad_ * dt + e.sigmaRad * e.sigmaRad + sigmaRad * sigmaRad;
    const double change = angleBetween(e.qCR, qCR);
    const double statistic = variance > 0.0 ? change * change / variance : 0.0;
    if (statistic > lastStatistic_) {
      lastStatistic_ = statistic;
      lastChangeDeg_ = rad2deg(change);
      lastOverS_ = dt;
    }
  }
  if (history_.empty() || t - history_.back().t >= kSpacingNs) history_.push_back({t, qCR, sigmaRad});
  drifting_ = lastStatistic_ > (drifting_ ? clearBound_ : bound_);
  return drifting_;
}

}  // namespace paonav::host
