#include "watch_silence.h"

#include <cstdio>

namespace paonav::cli {

std::string WatchSilence::line(TimeNs now) const {
  if (last_ < 0 || now - last_ <= limit_) return {};
  char buf[128];
  std::snprintf(buf, sizeof buf, "NOT LIVE  ----  no nav state for %.1f s (paonavd or the network stopped)",
                nsToSec(now - last_));
  return buf;
}

bool WatchSilence::firstTimePast(TimeNs now) {
  if (shown_ || line(now).empty()) return false;
  shown_ = true;
  return true;
}

}  // namespace paonav::cli
