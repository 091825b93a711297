#pragma once
// paonav-replay's engine: a replay daemon (Daemon::createReplay) configured
// as the recording says (or changed by the caller), fed every recorded event
// at its recorded host time, its nav states compared with the recorded ones.
//
// Identical means: every recorded nav state replayed, in order, each equal to
// the recorded one field by field except header.publish_time_ns (when the socket
// sent it) and latency.frame_processing_ms (how long this machine took),
// the two values that measure the machine rather than the inputs. A replay
// may publish a state or two more than recorded at the very end: a crash
// (kill -9) can come between an input's record and its output's.

#include <functional>
#include <string>
#include <vector>

#include "paonav/common/result.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::record {

struct ReplayOptions {
  std::string recording;                 // a file or a directory (RecordingSet::open)
  std::string workDir;                   // scratch state directory (kept); empty: a fresh one under /tmp, removed at the end
  // Changes to the recorded configuration: "fusion.filter=paper",
  // "input.stale_timeout_ms=200" (TOML values).
  std::vector<std::string> set;
  bool realtime = false;                 // sleep to the recorded times
  std::function<void(const v1::NavState&)> onNav;  // each replayed state (e.g. --publish)
};

struct ReplayResult {
  uint64_t records = 0;                  // envelopes read
  uint64_t recordedNav = 0, replayedNav = 0;
  uint64_t identical = 0;                // replayed states equal to the recorded ones (see above)
  uint64_t modeMismatches = 0;           // states whose mode (or live) differs
  double maxAngleDiffDeg = 0.0;          // radiographic, operative, anatomic and delta angles
  double rmsRadiographicDiffDeg = 0.0;   // over states where both were tracking
  uint64_t comparedTracking = 0;
  uint64_t replyMismatches = 0;          // command replies with another code
  std::string firstDifference;           // the first state that differed, described
  std::string readSummary;               // RecordingSet::summary()
  double seconds = 0.0;                  // recorded span
  bool configChanged = false;
  bool identicalRun() const { return identical == recordedNav && replayedNav >= recordedNav && replyMismatches == 0; }
};

Result<ReplayResult> runReplay(const ReplayOptions& options);

// The comparison text paonav-replay prints.
std::string describe(const ReplayResult& r);

}  // namespace paonav::record
