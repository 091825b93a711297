#pragma once
// The live IMU-to-marker calibration step of the workflow (DESIGN §3
// "Calibration"): while collecting, every processed frame is offered to the
// host core's PairCollector (pairs only when marker and IMU are both still,
// the pose is unambiguous and well reprojected, and differs from every pair
// taken); SOLVE runs the host core's Park & Martin solver over every (i, j)
// motion. This class adds what the live step needs around them: the
// collecting flag, the last decision (seen / still) and the user's hint.

#include <optional>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"
#include "paonav/host/calibration/hand_eye.h"
#include "paonav/host/calibration/pair_collector.h"

namespace paonav::daemon {

struct CalibrationPolicy {
  host::PairCollectorOptions collector;   // targetPairs, targetAxisSpread, stillness, separation
  host::HandEyeOptions solver;
  double maxResidualDeg = 2.0;            // worse solutions are refused (FAILED)
  int minPairsToSolve = 4;                // SOLVE's default minimum (CalibrateCommand.min_pairs = 0)
};

struct CalibrationProgressInfo {
  bool collecting = false;
  int pairs = 0;
  int pairsWanted = 0;
  double axisSpread = 0.0;     // sqrt(lambda_min / lambda_max) of the pair motions, 0..1
  double axisSpreadWanted = 0.0;
  bool markerStill = false;
  bool markerSeen = false;
  bool complete = false;       // pairs and spread both reached: solve now
  std::string hint;
};

class CalibrationSession {
 public:
  explicit CalibrationSession(CalibrationPolicy policy) : policy_(policy), collector_(policy.collector) {}

  void start();
  void stop() { collecting_ = false; }
  bool collecting() const { return collecting_; }

  // One processed frame. seen: the marker's pose was estimated; returns
  // true when a pair was taken.
  bool onFrame(const host::CalibrationObservation& obs, bool seen);
  CalibrationProgressInfo progress() const;
  int pairs() const { return static_cast<int>(collector_.pairs().size()); }
  // Park & Martin over the pairs taken; minPairs overrides the solver's minimum.
  Result<host::HandEyeResult> solve(int minPairs) const;
  const CalibrationPolicy& policy() const { return policy_; }

 private:
  CalibrationPolicy policy_;
  host::PairCollector collector_;
  bool collecting_ = false;
  bool lastSeen_ = false;
  std::optional<host::PairDecision> last_;
};

}  // namespace paonav::daemon
