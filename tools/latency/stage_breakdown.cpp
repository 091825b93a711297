#include "stage_breakdown.h"

#include <cmath>

#include "paonav/v1/frame.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::latency {

void StageBreakdown::add(const v1::RecordEnvelope& e) {
  if (e.kind() == v1::RECORD_KIND_INPUT && e.source() == "tracker" && e.topic() == "frame") {
    v1::CameraFrame f;
    if (!f.ParseFromString(e.payload())) return;
    FrameTimes& t = frames_[{f.header().session_id(), f.header().sequence()}];
    t.capture = f.header().capture_time_ns();
    t.ready = f.ready_time_ns();
    t.publish = f.header().publish_time_ns();
    t.receive = e.receive_time_ns();
    t.encodeUs = f.encode_time_us();
  } else if (e.kind() == v1::RECORD_KIND_NAV) {
    v1::NavState n;
    if (!n.ParseFromString(e.payload()) || !n.has_detection() || n.detection().frame_capture_time_ns() == 0)
      return;
    const Key key{n.detection().frame_session_id(), n.detection().frame_sequence()};
    // emplace keeps the first: later states repeat the same detection.
    nav_.emplace(key, NavTimes{n.header().publish_time_ns(), n.latency().tracker_clock_offset_ms()});
  }
}

StageLatencies StageBreakdown::between(TimeNs fromNs, TimeNs toNs) const {
  StageLatencies out;
  for (const auto& [key, f] : frames_) {
    if (f.receive < fromNs || f.receive >= toNs) continue;
    const auto nav = nav_.find(key);
    if (nav == nav_.end()) continue;  // superseded, refused, or published after the recording was read
    if (f.ready == 0) {
      ++out.framesWithoutReady;
      continue;
    }
    const TimeNs offset = static_cast<TimeNs>(std::llround(nav->second.offsetMs * 1e6));
    const auto host = [&](TimeNs device) { return device - offset; };
    ++out.frames;
    out.cameraMs.push_back(nsToMs(f.ready - f.capture));
    out.trackerMs.push_back(nsToMs(f.publish - f.ready));
    out.encodeMs.push_back(f.encodeUs / 1000.0);
    out.transportMs.push_back(nsToMs(f.receive - host(f.publish)));
    out.paonavdMs.push_back(nsToMs(nav->second.publish - f.receive));
  }
  return out;
}

}  // namespace paonav::latency
