// The simulated camera on the scenario timeline: frame k captured at epoch +
// k/fps (mid-exposure) and handed over when a sensor would have it in memory
// (after the rest of the exposure and the readout), skips (and counts) frames
// when the consumer falls behind, and its frames survive JPEG at the default
// quality with sub-0.3 px corners.

#include <gtest/gtest.h>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include <map>

#include "paonav/common/scenario.h"
#include "paonav/tracker/encoder.h"
#include "paonav/tracker/sim/sim_source.h"

namespace paonav::tracker::sim {
namespace {

constexpr TimeNs kEpoch = 5'000'000'000;

SourceConfig config(double fps, int w = 320, int h = 240) {
  SourceConfig c;
  c.width = w;
  c.height = h;
  c.fps = fps;
  return c;
}

TEST(SimSourceTest, FramesAreStampedOnTheScenarioTimeline) {
  ManualClock clock(kEpoch);
  auto src = SimSource::create(Scenario::builtIn(), config(60), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  for (uint64_t k = 0; k < 10; ++k) {
    auto f = (*src)->next(1000);
    ASSERT_TRUE(f.ok());
    ASSERT_TRUE(f->has_value());
    const Frame& frame = **f;
    EXPECT_EQ(frame.index, k);
    EXPECT_EQ(frame.captureTimeNs, kEpoch + static_cast<TimeNs>(std::llround(k * 1e9 / 60)));
    // Handed over when the exposure has ended (a global shutter): not before, not later.
    EXPECT_EQ(clock.now(), frame.captureTimeNs + (*src)->readoutDelay());
    EXPECT_EQ(frame.width, 320);
    EXPECT_EQ(frame.height, 240);
    EXPECT_GE(frame.stride, frame.width);
    EXPECT_EQ(frame.frameDurationUs, 16667u);
    EXPECT_GT(frame.exposureUs, 0u);
  }
  EXPECT_EQ((*src)->dropped(), 0u);
  const Scenario scenario = Scenario::builtIn();
  const CameraSimModel& cam = scenario.spec().camera;
  ASSERT_EQ(cam.lineTimeUs, 0.0);
  EXPECT_EQ((*src)->readoutDelay(), static_cast<TimeNs>(std::llround(cam.exposureUs * 1e3 / 2)));
}

TEST(SimSourceTest, ARollingShutterHandsTheFrameOverAfterItsLastRowIsRead) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.exposureUs = 2000;
  spec.camera.lineTimeUs = 10;  // at the native size
  auto scenario = Scenario::fromSpec(spec);
  ASSERT_TRUE(scenario.ok());
  ManualClock clock(kEpoch);
  // Rendered smaller than native: the readout spans the same time.
  auto src = SimSource::create(*scenario, config(60), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  const TimeNs expected = msToNs(1.0) + static_cast<TimeNs>(std::llround(10e3 * spec.camera.intrinsics.height / 2.0));
  EXPECT_EQ((*src)->readoutDelay(), expected);
  auto f = (*src)->next(1000);
  ASSERT_TRUE(f.ok() && f->has_value());
  EXPECT_EQ((**f).captureTimeNs, kEpoch);
  EXPECT_EQ(clock.now(), kEpoch + expected);
}

TEST(SimSourceTest, CountsTheRendersApartFromTheFramesTheyBecome) {
  ManualClock clock(kEpoch);
  auto src = SimSource::create(Scenario::builtIn(), config(60), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  for (int k = 0; k < 5; ++k) ASSERT_TRUE((*src)->next(1000)->has_value());
  std::map<std::string, uint64_t> c;
  for (const auto& [name, value] : (*src)->counters()) c[name] = value;
  EXPECT_EQ(c.at("sim_frames_rendered"), 5u);  // the warm-up render at start is not a frame
  EXPECT_EQ(c.at("sim_render_late"), 0u);      // the manual clock stands still while rendering
  EXPECT_TRUE(c.count("sim_render_cpu_ms"));
}

TEST(SimSourceTest, JoiningALaterTimelineStartsAtTheNextDueFrame) {
  ManualClock clock(kEpoch + secToNs(10.005));
  auto src = SimSource::create(Scenario::builtIn(), config(30), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  auto f = (*src)->next(1000);
  ASSERT_TRUE(f.ok() && f->has_value());
  EXPECT_EQ((**f).index, 301u);  // 10.005 s at 30 fps: frame 300 was at 10.0 s
  EXPECT_EQ((**f).captureTimeNs, kEpoch + static_cast<TimeNs>(std::llround(301 * 1e9 / 30)));
}

TEST(SimSourceTest, FallingBehindSkipsToTheCurrentFrameAndCountsTheDrops) {
  ManualClock clock(kEpoch);
  auto src = SimSource::create(Scenario::builtIn(), config(50), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  ASSERT_TRUE((*src)->next(1000)->has_value());  // frame 0
  clock.advance(msToNs(105));                     // the consumer stalled: frames 1..5 passed
  auto f = (*src)->next(1000);
  ASSERT_TRUE(f.ok() && f->has_value());
  EXPECT_EQ((**f).index, 5u);                     // the newest exposed frame, no latency built
  EXPECT_EQ((**f).captureTimeNs, kEpoch + msToNs(100));
  EXPECT_EQ((*src)->dropped(), 4u);
}

TEST(SimSourceTest, TimesOutWhenTheNextFrameIsNotDueYet) {
  ManualClock clock(kEpoch);
  auto src = SimSource::create(Scenario::builtIn(), config(1), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  ASSERT_TRUE((*src)->next(10)->has_value());   // frame 0, captured at the epoch
  const TimeNs handedOver = clock.now();
  EXPECT_EQ(handedOver, kEpoch + (*src)->readoutDelay());
  auto f = (*src)->next(100);                   // frame 1 is 1 s away
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->has_value());
  EXPECT_EQ(clock.now(), handedOver + msToNs(100));
}

TEST(SimSourceTest, RequiresStart) {
  ManualClock clock(kEpoch);
  auto src = SimSource::create(Scenario::builtIn(), config(30), kEpoch, clock);
  ASSERT_TRUE(src.ok());
  EXPECT_FALSE((*src)->next(10).ok());
}

TEST(SimSourceTest, RejectsBadRates) {
  ManualClock clock(kEpoch);
  EXPECT_FALSE(SimSource::create(Scenario::builtIn(), config(0), kEpoch, clock).ok());
  EXPECT_FALSE(SimSource::create(Scenario::builtIn(), config(-5), kEpoch, clock).ok());
}

TEST(SimSourceTest, DefaultJpegQualityKeepsCornersWithinAThirdOfAPixel) {
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok());
  auto enc = JpegEncoder::create();
  auto dict = cv::aruco::getPredefinedDictionary(*arucoDictionaryId(scenario.spec().marker.dictionary));
  for (TimeNs t : {scenario.trackingStart(), scenario.trackingStart() + secToNs(3.3)}) {
    const RenderedFrame f = renderer->render(t, 7);
    ASSERT_TRUE(f.cornersInImage);
    std::string jpeg, pixels;
    ASSERT_TRUE(enc->encode({f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])},
                            kDefaultJpegQuality, &jpeg)
                    .ok());
    int w = 0, h = 0;
    ASSERT_TRUE(decodeJpegGray(jpeg, &pixels, &w, &h).ok());
    cv::Mat decoded(h, w, CV_8U, pixels.data());
    std::vector<int> ids;
    std::vector<std::vector<cv::Point2f>> corners;
    cv::aruco::detectMarkers(decoded, dict, corners, ids);
    ASSERT_EQ(ids.size(), 1u);
    cv::cornerSubPix(decoded, corners[0], cv::Size(7, 7), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
    for (int k = 0; k < 4; ++k)
      EXPECT_LT(std::hypot(corners[0][k].x - f.corners[k].x(), corners[0][k].y - f.corners[k].y()), 0.3)
          << "corner " << k;
  }
}

}  // namespace
}  // namespace paonav::tracker::sim
