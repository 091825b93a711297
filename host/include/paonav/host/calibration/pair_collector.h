#pragma once
// The calibration pair collection policy paonavd runs live: a pair (R_C_A,
// R_R_I) is taken only when the marker and the IMU have both been still over
// a window, the pose is unambiguous and well reprojected, and the pose
// differs enough from every pair already taken. Progress reports the pairs,
// the rotation-axis spread of the motions and a hint for the user.

#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/host/calibration/hand_eye.h"

namespace paonav::host {

struct PairCollectorOptions {
  double stillWindowS = 0.5;          // both still over this long
  double maxMarkerMotionDeg = 0.5;    // largest rotation of R_C_A within the window
  double maxImuMotionDeg = 0.5;       // largest rotation of R_R_I within the window
  double maxReprojectionErrorPx = 1.5;
  double minSeparationDeg = 10.0;     // from every accepted pair (marker orientation)
  int targetPairs = 12;
  double targetAxisSpread = 0.3;      // sqrt(lambda_min / lambda_max) wanted
  double maxGapS = 0.2;               // observations further apart break the window
  // The marker's stillness limit follows its measured pose jitter: at least
  // maxMarkerMotionDeg, else jitterFactor x the per-axis frame jitter (a
  // still window's largest angle to its newest pose stays below half the
  // limit for noise alone), at most maxScaledMarkerMotionDeg. The jitter is
  // estimated from the 30th percentile of the frame-to-frame rotation over
  // the last jitterWindowS (robust to the moves between poses, which take a
  // minority of the frames there), once jitterMinSamples are in.
  double jitterFactor = 10.0;
  double jitterWindowS = 4.0;
  int jitterMinSamples = 15;
  double maxScaledMarkerMotionDeg = 4.0;
};

// One frame's worth: the chosen marker pose and the IMU at the frame's time.
struct CalibrationObservation {
  TimeNs t = 0;                       // host ns, increasing
  Quat qCA = Quat::Identity();        // R_C_A (chosen IPPE solution)
  double reprojectionErrorPx = 0.0;
  bool ambiguous = false;             // IPPE pair not clearly separated
  std::optional<Quat> qRI;            // R_R_I slerped at t; nullopt: no IMU
  std::optional<double> imuMotionDeg; // IMU motion over the still window, if known
};

enum class PairDecision {
  kAccepted,
  kCollecting,      // still, but the window is not yet long enough
  kMarkerMoving,
  kImuMoving,
  kNoImu,
  kPoorPose,        // reprojection error too large
  kAmbiguous,
  kTooClose,        // too similar to a pair already taken
  kComplete,        // enough pairs; nothing more taken
};
const char* pairDecisionName(PairDecision d);

struct CollectorProgress {
  int pairs = 0;
  int targetPairs = 0;
  double axisSpread = 0.0;    // axisSpreadOf(the motions between accepted pairs), 0..1
  double markerJitterDeg = 0.0;       // measured per-axis frame jitter of R_C_A, deg (0: not yet)
  double markerStillLimitDeg = 0.0;   // the stillness limit in force, deg
  bool ready = false;         // enough pairs and spread to calibrate
  std::string hint;           // what the user should do next
};

class PairCollector {
 public:
  explicit PairCollector(const PairCollectorOptions& options = {});

  // Errors (state unchanged): kInvalidArgument for non-finite/non-unit
  // quaternions, kOutOfRange for a time not after the previous observation.
  Result<PairDecision> offer(const CalibrationObservation& obs);
  CollectorProgress progress() const;
  const std::vector<HandEyePair>& pairs() const { return pairs_; }
  void clear();

 private:
  struct Entry {
    TimeNs t;
    Quat qCA;
    Quat qRI;
  };
  PairCollectorOptions options_;
  std::deque<Entry> window_;
  std::vector<HandEyePair> pairs_;
  std::optional<TimeNs> lastT_;
  // Frame-to-frame rotation of usable poses (time, deg) for the jitter.
  std::deque<std::pair<TimeNs, double>> steps_;
  std::optional<std::pair<TimeNs, Quat>> lastPose_;
  double jitterDeg() const;
  double markerLimitDeg() const;
};

}  // namespace paonav::host
