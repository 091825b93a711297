#include "paonav/daemon/calibration_session.h"

namespace paonav::daemon {

void CalibrationSession::start() {
  collector_.clear();
  collecting_ = true;
  lastSeen_ = false;
  last_.reset();
}

bool CalibrationSession::onFrame(const host::CalibrationObservation& obs, bool seen) {
  if (!collecting_) return false;
  lastSeen_ = seen;
  if (!seen) {
    last_.reset();
    return false;
  }
  auto d = collector_.offer(obs);
  if (!d.ok()) return false;  // out-of-order frame time: ignored, collector unchanged
  last_ = *d;
  return *d == host::PairDecision::kAccepted;
}

CalibrationProgressInfo CalibrationSession::progress() const {
  const auto c = collector_.progress();
  CalibrationProgressInfo p;
  p.collecting = collecting_;
  p.pairs = c.pairs;
  p.pairsWanted = policy_.collector.targetPairs;
  p.axisSpread = c.axisSpread;
  p.axisSpreadWanted = policy_.collector.targetAxisSpread;
  p.markerSeen = lastSeen_;
  using D = host::PairDecision;
  p.markerStill = last_ && (*last_ == D::kAccepted || *last_ == D::kCollecting || *last_ == D::kTooClose ||
                            *last_ == D::kComplete);
  p.complete = p.pairs >= p.pairsWanted && p.axisSpread >= p.axisSpreadWanted;
  if (!collecting_) p.hint = "not collecting";
  else if (p.complete) p.hint = "enough poses: solve now";
  else if (!lastSeen_) p.hint = "show the marker to the camera";
  else if (last_ && *last_ == D::kTooClose) p.hint = "pose already taken: tilt the marker to a new orientation";
  else if (last_ && (*last_ == D::kMarkerMoving || *last_ == D::kImuMoving)) p.hint = "hold the marker still";
  else if (last_ && *last_ == D::kNoImu) p.hint = "no IMU data at the frame time";
  else if (last_ && (*last_ == D::kPoorPose || *last_ == D::kAmbiguous)) p.hint = "marker seen poorly: face the camera more, closer";
  else p.hint = c.hint;
  return p;
}

Result<host::HandEyeResult> CalibrationSession::solve(int minPairs) const {
  host::HandEyeOptions o = policy_.solver;
  if (minPairs > 0) o.minPairs = minPairs;
  return host::calibrateHandEye(collector_.pairs(), o);
}

}  // namespace paonav::daemon
