#pragma once
// `paonav watch` redraws one status line in place. While paonavd (or the
// network) is silent nothing redraws it, so the last "live" angles would
// stay on screen, looking current, until --timeout-ms gives up. Past the
// nav silence limit (--silent-ms, as the web page's 300 ms) the line is
// replaced by one that says NOT LIVE and for how long nothing came.
#include <string>

#include "paonav/common/clock.h"

namespace paonav::cli {

constexpr double kDefaultSilentMs = 300.0;

class WatchSilence {
 public:
  explicit WatchSilence(TimeNs limit) : limit_(limit) {}

  // A nav state arrived at `now`.
  void heard(TimeNs now) {
    last_ = now;
    shown_ = false;
  }
  // The line to show at `now` when nothing arrived: empty while within the
  // limit (or before the first state, which --timeout-ms covers).
  std::string line(TimeNs now) const;
  // For a log (not a terminal): true once per silence, when it is first
  // past the limit.
  bool firstTimePast(TimeNs now);

 private:
  TimeNs limit_;
  TimeNs last_ = -1;
  bool shown_ = false;
};

}  // namespace paonav::cli
