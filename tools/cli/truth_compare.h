#pragma once
// `paonav watch --truth sim[:FILE] --sim-epoch NS`: ground truth from the
// scenario beside the live angles, and the summary at the end — mean absolute
// and maximum error of radiographic inclination and anteversion against
// ground truth while the output was live, and the time spent in each mode.
// Scenario time of a nav state = its capture time (host CLOCK_MONOTONIC,
// the clock every simulated device shares) - the sim epoch.

#include <map>
#include <optional>
#include <string>

#include "paonav/common/acetabular.h"
#include "paonav/common/clock.h"
#include "paonav/common/scenario.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::cli {

struct ErrorStats {
  uint64_t samples = 0;
  double sumAbs = 0.0, sumSq = 0.0, maxAbs = 0.0;
  void add(double e);
  double meanAbs() const { return samples ? sumAbs / static_cast<double>(samples) : 0.0; }
  double rms() const;
};

struct TruthSample {
  double scenarioS = 0.0;
  std::string phase;
  AnglePair radiographic;
};

class TruthCompare {
 public:
  // spec: "sim" (built-in scenario) or "sim:FILE".
  static Result<TruthCompare> create(const std::string& spec, TimeNs simEpoch);

  // Records one nav state; returns the truth at its time.
  TruthSample add(const v1::NavState& nav);
  double scenarioDurationS() const { return nsToSec(scenario_.duration()); }
  double scenarioTimeS(TimeNs hostNow) const { return nsToSec(hostNow - epoch_); }

  // Multi-line text summary / one JSON object.
  std::string summaryText() const;
  std::string summaryJson() const;
  const ErrorStats& inclination() const { return ri_; }
  const ErrorStats& anteversion() const { return ra_; }

 private:
  TruthCompare(Scenario s, TimeNs epoch) : scenario_(std::move(s)), epoch_(epoch) {}
  Scenario scenario_;
  TimeNs epoch_;
  ErrorStats ri_, ra_;
  std::map<std::string, double> modeSeconds_;
  TimeNs lastT_ = -1;
  std::string lastMode_;
  double liveSeconds_ = 0.0;
  bool lastLive_ = false;
  uint64_t messages_ = 0;
};

// "TRACKING_OPTICAL" from NAV_MODE_TRACKING_OPTICAL.
std::string modeText(v1::NavMode mode);

}  // namespace paonav::cli
