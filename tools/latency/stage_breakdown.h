#pragma once
// Where a frame's capture -> nav publish time goes, stage by stage, from
// paonavd's session recording (DESIGN §8: every frame it received, with the
// loop's receive time, and every nav state it published). For each frame
// that reached a nav state:
//   camera     ready - capture            the rest of the exposure, readout, ISP
//                                         (for the simulated camera: its model)
//   tracker    frame publish - ready      JPEG encode, serialise
//   transport  paonavd receive - publish  CURVE, TCP, paonavd noticing the frame
//   paonavd    nav publish - receive      parse, checks, decode, pipeline, publish
// Tracker times go to the host clock with the tracker offset the nav state
// carries (host = device - offset). The four add up to capture_to_publish.

#include <cstdint>
#include <map>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/v1/recording.pb.h"

namespace paonav::latency {

struct StageLatencies {
  std::vector<double> cameraMs, trackerMs, encodeMs, transportMs, paonavdMs;
  uint64_t frames = 0;              // frames counted (reached a nav state, ready time reported)
  uint64_t framesWithoutReady = 0;  // reached a nav state, no ready time (an older tracker)
};

class StageBreakdown {
 public:
  // Takes the envelopes of interest (tracker frames, nav states); others are ignored.
  void add(const v1::RecordEnvelope& e);
  // The frames paonavd received in [fromNs, toNs) (host clock).
  StageLatencies between(TimeNs fromNs, TimeNs toNs) const;

 private:
  struct FrameTimes {
    TimeNs capture = 0, ready = 0, publish = 0;  // tracker clock
    TimeNs receive = 0;                          // host clock
    uint32_t encodeUs = 0;
  };
  struct NavTimes {
    TimeNs publish = 0;   // host clock
    double offsetMs = 0;  // tracker - host
  };
  // By (tracker session, frame sequence): a restarted tracker counts again from 0.
  using Key = std::pair<uint64_t, uint64_t>;
  std::map<Key, FrameTimes> frames_;
  std::map<Key, NavTimes> nav_;  // the first nav state that carried the frame
};

}  // namespace paonav::latency
