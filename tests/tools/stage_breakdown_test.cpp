// paonav-latency's per-stage breakdown from paonavd's recording: each frame's
// capture -> nav publish split into camera, tracker, transport and paonavd,
// with the tracker's times moved to the host clock by the nav state's offset.

#include <gtest/gtest.h>

#include "paonav/v1/frame.pb.h"
#include "paonav/v1/nav.pb.h"
#include "stage_breakdown.h"

namespace paonav::latency {
namespace {

constexpr uint64_t kSession = 77;

v1::RecordEnvelope frameEnvelope(uint64_t session, uint64_t seq, TimeNs capture, TimeNs ready, TimeNs publish,
                                 TimeNs receive) {
  v1::CameraFrame f;
  f.mutable_header()->set_session_id(session);
  f.mutable_header()->set_sequence(seq);
  f.mutable_header()->set_capture_time_ns(capture);
  f.mutable_header()->set_publish_time_ns(publish);
  f.set_ready_time_ns(ready);
  f.set_encode_time_us(1500);
  v1::RecordEnvelope e;
  e.set_kind(v1::RECORD_KIND_INPUT);
  e.set_source("tracker");
  e.set_topic("frame");
  e.set_receive_time_ns(receive);
  e.set_payload(f.SerializeAsString());
  return e;
}

v1::RecordEnvelope navEnvelope(uint64_t session, uint64_t seq, TimeNs capture, TimeNs publish,
                               double offsetMs) {
  v1::NavState n;
  n.mutable_header()->set_publish_time_ns(publish);
  n.mutable_detection()->set_frame_session_id(session);
  n.mutable_detection()->set_frame_sequence(seq);
  n.mutable_detection()->set_frame_capture_time_ns(capture);
  n.mutable_latency()->set_tracker_clock_offset_ms(offsetMs);
  v1::RecordEnvelope e;
  e.set_kind(v1::RECORD_KIND_NAV);
  e.set_source("host");
  e.set_topic("nav");
  e.set_receive_time_ns(publish);
  e.set_payload(n.SerializeAsString());
  return e;
}

TEST(StageBreakdownTest, SplitsCaptureToPublishIntoTheFourStagesOnTheHostClock) {
  StageBreakdown b;
  // The tracker's clock runs 2 ms ahead of the host's (offset = device - host).
  const TimeNs capture = msToNs(1000), ready = msToNs(1004), publish = msToNs(1006.25);
  const TimeNs receive = msToNs(1004.75), navPublish = msToNs(1006.5);
  b.add(frameEnvelope(kSession, 5, capture, ready, publish, receive));
  b.add(navEnvelope(kSession, 5, capture, navPublish, 2.0));
  b.add(navEnvelope(kSession, 5, capture, navPublish + msToNs(10), 2.0));  // a later state repeating it
  const StageLatencies s = b.between(msToNs(900), msToNs(1100));
  ASSERT_EQ(s.frames, 1u);
  EXPECT_DOUBLE_EQ(s.cameraMs[0], 4.0);
  EXPECT_DOUBLE_EQ(s.trackerMs[0], 2.25);
  EXPECT_DOUBLE_EQ(s.encodeMs[0], 1.5);
  EXPECT_DOUBLE_EQ(s.transportMs[0], 0.5);  // 1004.75 - (1006.25 - 2)
  EXPECT_DOUBLE_EQ(s.paonavdMs[0], 1.75);   // the first nav state carrying the frame
  // The stages add up to capture -> publish on the host clock.
  EXPECT_DOUBLE_EQ(s.cameraMs[0] + s.trackerMs[0] + s.transportMs[0] + s.paonavdMs[0],
                   nsToMs(navPublish - (capture - msToNs(2.0))));
}

TEST(StageBreakdownTest, CountsOnlyFramesReceivedInTheWindowThatReachedANavState) {
  StageBreakdown b;
  b.add(frameEnvelope(kSession, 1, msToNs(10), msToNs(14), msToNs(16), msToNs(17)));  // before the window
  b.add(navEnvelope(kSession, 1, msToNs(10), msToNs(19), 0));
  b.add(
      frameEnvelope(kSession, 2, msToNs(110), msToNs(114), msToNs(116), msToNs(117)));  // superseded: no nav
  b.add(frameEnvelope(kSession, 3, msToNs(127), msToNs(131), msToNs(133), msToNs(134)));
  b.add(navEnvelope(kSession, 3, msToNs(127), msToNs(136), 0));
  b.add(frameEnvelope(kSession, 4, msToNs(144), 0, msToNs(150), msToNs(151)));  // no ready time reported
  b.add(navEnvelope(kSession, 4, msToNs(144), msToNs(153), 0));
  const StageLatencies s = b.between(msToNs(100), msToNs(200));
  EXPECT_EQ(s.frames, 1u);
  EXPECT_EQ(s.framesWithoutReady, 1u);
  ASSERT_EQ(s.paonavdMs.size(), 1u);
  EXPECT_DOUBLE_EQ(s.paonavdMs[0], 2.0);
}

TEST(StageBreakdownTest, ARestartedTrackerDoesNotMixItsFramesWithTheOldOnes) {
  StageBreakdown b;
  b.add(frameEnvelope(1, 9, msToNs(100), msToNs(104), msToNs(106), msToNs(107)));
  b.add(frameEnvelope(2, 9, msToNs(200), msToNs(204), msToNs(206), msToNs(207)));
  b.add(navEnvelope(2, 9, msToNs(200), msToNs(210), 0));
  const StageLatencies s = b.between(0, msToNs(1000));
  ASSERT_EQ(s.frames, 1u);
  EXPECT_DOUBLE_EQ(s.paonavdMs[0], 3.0);  // session 2's frame, not session 1's of the same sequence
}

TEST(StageBreakdownTest, IgnoresOtherRecordsAndUnparsablePayloads) {
  StageBreakdown b;
  v1::RecordEnvelope imu;
  imu.set_kind(v1::RECORD_KIND_INPUT);
  imu.set_source("marker");
  imu.set_topic("imu");
  imu.set_payload("not a frame");
  b.add(imu);
  v1::RecordEnvelope garbage = frameEnvelope(kSession, 1, 0, 0, 0, 0);
  garbage.set_payload("\xff\xff\xff");
  b.add(garbage);
  EXPECT_EQ(b.between(0, msToNs(1000)).frames, 0u);
}

}  // namespace
}  // namespace paonav::latency
