#include "paonav/host/calibration/pair_collector.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "paonav/host/fusion/orientation_filter.h"

namespace paonav::host {

const char* pairDecisionName(PairDecision d) {
  switch (d) {
    case PairDecision::kAccepted: return "accepted";
    case PairDecision::kCollecting: return "collecting";
    case PairDecision::kMarkerMoving: return "marker-moving";
    case PairDecision::kImuMoving: return "imu-moving";
    case PairDecision::kNoImu: return "no-imu";
    case PairDecision::kPoorPose: return "poor-pose";
    case PairDecision::kAmbiguous: return "ambiguous";
    case PairDecision::kTooClose: return "too-close";
    case PairDecision::kComplete: return "complete";
  }
  return "?";
}

PairCollector::PairCollector(const PairCollectorOptions& options) : options_(options) {}

void PairCollector::clear() {
  window_.clear();
  pairs_.clear();
  lastT_.reset();
  steps_.clear();
  lastPose_.reset();
}

double PairCollector::jitterDeg() const {
  if (static_cast<int>(steps_.size()) < std::max(1, options_.jitterMinSamples)) return 0.0;
  std::vector<double> a;
  for (const auto& [t, deg] : steps_) a.push_back(deg);
  const size_t k = (a.size() * 3) / 10;
  std::nth_element(a.begin(), a.begin() + static_cast<long>(k), a.end());
  // The difference of two poses with per-axis noise s is Maxwell distributed
  // with scale s sqrt(2), whose 30th percentile is 1.2 s sqrt(2) = 1.70 s.
  return a[k] / 1.697;
}

double PairCollector::markerLimitDeg() const {
  const double scaled = std::min(options_.jitterFactor * jitterDeg(), options_.maxScaledMarkerMotionDeg);
  return std::max(options_.maxMarkerMotionDeg, scaled);
}

Result<PairDecision> PairCollector::offer(const CalibrationObservation& obs) {
  PAONAV_TRY(validateQuat(obs.qCA, "marker R_C_A"));
  if (obs.qRI) PAONAV_TRY(validateQuat(*obs.qRI, "IMU R_R_I"));
  if (lastT_ && obs.t <= *lastT_)
    return Error(ErrorCode::kOutOfRange, "calibration observation not after the previous one");
  lastT_ = obs.t;

  if (static_cast<int>(pairs_.size()) >= options_.targetPairs && progress().ready) return PairDecision::kComplete;
  if (!obs.qRI) {
    window_.clear();
    return PairDecision::kNoImu;
  }
  if (obs.reprojectionErrorPx > options_.maxReprojectionErrorPx) {
    window_.clear();
    return PairDecision::kPoorPose;
  }
  if (obs.ambiguous) {
    window_.clear();
    return PairDecision::kAmbiguous;
  }
  if (lastPose_ && nsToSec(obs.t - lastPose_->first) <= options_.maxGapS)
    steps_.emplace_back(obs.t, rad2deg(angleBetween(lastPose_->second, obs.qCA)));
  lastPose_.emplace(obs.t, obs.qCA.normalized());
  while (!steps_.empty() && nsToSec(obs.t - steps_.front().first) > options_.jitterWindowS) steps_.pop_front();
  if (!window_.empty() && nsToSec(obs.t - window_.back().t) > options_.maxGapS) window_.clear();
  window_.push_back({obs.t, obs.qCA.normalized(), obs.qRI->normalized()});
  while (window_.size() > 2 && nsToSec(obs.t - window_[1].t) >= options_.stillWindowS) window_.pop_front();

  // Stillness of both over the window (largest angle to the newest is at
  // least half the largest pairwise angle: compare with half the limit).
  double markerMotion = 0.0, imuMotion = 0.0;
  for (const Entry& e : window_) {
    markerMotion = std::max(markerMotion, rad2deg(angleBetween(e.qCA, window_.back().qCA)));
    imuMotion = std::max(imuMotion, rad2deg(angleBetween(e.qRI, window_.back().qRI)));
  }
  if (obs.imuMotionDeg) imuMotion = std::max(imuMotion, *obs.imuMotionDeg);
  if (markerMotion > 0.5 * markerLimitDeg()) {
    window_.erase(window_.begin(), window_.end() - 1);
    return PairDecision::kMarkerMoving;
  }
  if (imuMotion > 0.5 * options_.maxImuMotionDeg && !obs.imuMotionDeg) {
    window_.erase(window_.begin(), window_.end() - 1);
    return PairDecision::kImuMoving;
  }
  if (obs.imuMotionDeg && *obs.imuMotionDeg > options_.maxImuMotionDeg) {
    window_.erase(window_.begin(), window_.end() - 1);
    return PairDecision::kImuMoving;
  }
  if (nsToSec(window_.back().t - window_.front().t) < options_.stillWindowS) return PairDecision::kCollecting;

  std::vector<Quat> qa, qi;
  for (const Entry& e : window_) {
    qa.push_back(e.qCA);
    qi.push_back(e.qRI);
  }
  auto ma = averageQuaternions(qa);
  auto mi = averageQuaternions(qi);
  if (!ma.ok() || !mi.ok()) return PairDecision::kCollecting;
  for (const HandEyePair& p : pairs_)
    if (rad2deg(angleBetween(p.qCA, ma->mean)) < options_.minSeparationDeg) return PairDecision::kTooClose;
  pairs_.push_back({obs.t, ma->mean, mi->mean});
  window_.clear();
  return PairDecision::kAccepted;
}

CollectorProgress PairCollector::progress() const {
  CollectorProgress p;
  p.pairs = static_cast<int>(pairs_.size());
  p.targetPairs = options_.targetPairs;
  std::vector<Vec3> motions;
  Mat3 B = Mat3::Zero();
  for (size_t i = 0; i < pairs_.size(); ++i)
    for (size_t j = i + 1; j < pairs_.size(); ++j) {
      const Vec3 b = logQuat(pairs_[i].qCA.conjugate() * pairs_[j].qCA);  // in A
      motions.push_back(b);
      B += b * b.transpose();
    }
  Eigen::SelfAdjointEigenSolver<Mat3> es(B);
  p.axisSpread = axisSpreadOf(motions);
  p.markerJitterDeg = jitterDeg();
  p.markerStillLimitDeg = markerLimitDeg();
  p.ready = p.pairs >= std::min(options_.targetPairs, 4) && p.axisSpread >= options_.targetAxisSpread;
  if (p.pairs == 0) {
    p.hint = "hold the marker still in front of the camera";
  } else if (p.pairs < 3 || p.axisSpread < options_.targetAxisSpread) {
    int axis = 0;
    if (p.pairs >= 2) es.eigenvectors().col(0).cwiseAbs().maxCoeff(&axis);
    p.hint = "tilt the marker 15-30 deg about its " + std::string(1, static_cast<char>('x' + axis)) +
             " axis and hold it still";
  } else if (p.pairs < options_.targetPairs) {
    p.hint = "hold the marker still at a new orientation (" + std::to_string(options_.targetPairs - p.pairs) +
             " more)";
  } else {
    p.hint = "enough pairs: calibrate";
  }
  return p;
}

}  // namespace paonav::host
