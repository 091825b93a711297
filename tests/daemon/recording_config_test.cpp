// The processing options a recording's header carries read back to the
// same values (a replay runs the configuration that was recorded), and the
// [recording] options are validated like every other key.
#include <gtest/gtest.h>

#include "paonav/common/config.h"
#include "paonav/daemon/config.h"

namespace paonav::daemon {
namespace {

TEST(ProcessingConfigToml, ReadsBackToTheSameProcessingOptions) {
  DaemonConfig c;
  c.fusion = "paper";
  c.markerId = 23;
  c.markerSizeM = 0.0351234567891234;
  c.gateChi2 = 1.0 / 3.0;
  c.staleTimeoutMs = 212.5;
  c.maxFrameBytes = 5u << 20;
  c.rejectRun = 7;
  c.side = Side::kLeft;
  c.nativeInclinationDeg = 47.123456789012345;
  c.planFromConfig = false;
  c.trackMaxImuOnlyS = 0;
  c.navRateHz = 50;
  c.deviceId = "host \"A\"";
  const std::string text = processingConfigToml(c);
  auto doc = parseToml(text, "<header>");
  ASSERT_TRUE(doc.ok()) << doc.error().message << "\n" << text;
  auto back = readDaemonConfig(*doc);
  ASSERT_TRUE(back.ok()) << back.error().message << "\n" << text;
  EXPECT_EQ(back->fusion, "paper");
  EXPECT_EQ(back->markerId, 23);
  EXPECT_EQ(back->markerSizeM, c.markerSizeM);  // bit for bit: 17 digits
  EXPECT_EQ(back->gateChi2, c.gateChi2);
  EXPECT_EQ(back->staleTimeoutMs, 212.5);
  EXPECT_EQ(back->maxFrameBytes, c.maxFrameBytes);
  EXPECT_EQ(back->rejectRun, 7);
  EXPECT_EQ(back->side, Side::kLeft);
  EXPECT_EQ(back->nativeInclinationDeg, c.nativeInclinationDeg);
  EXPECT_FALSE(back->planFromConfig);
  EXPECT_EQ(back->trackMaxImuOnlyS, 0.0);
  EXPECT_EQ(back->navRateHz, 50.0);
  EXPECT_EQ(back->deviceId, "host \"A\"");
  // Nothing that names this machine.
  EXPECT_EQ(text.find("endpoint"), std::string::npos);
  EXPECT_EQ(text.find("key"), std::string::npos);
  EXPECT_EQ(text.find("intrinsics"), std::string::npos);
}

TEST(RecordingConfig, DefaultsAndRangesNameTheKey) {
  auto d = readDaemonConfig(emptyToml());
  ASSERT_TRUE(d.ok());
  EXPECT_TRUE(d->recording.enabled);
  EXPECT_EQ(d->recording.fsyncIntervalMs, 1000.0);
  EXPECT_TRUE(d->recording.directory.empty());
  auto bad = parseToml("[recording]\nfsync_interval_ms = 0\n", "paonavd.toml");
  ASSERT_TRUE(bad.ok());
  auto r = readDaemonConfig(*bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("recording.fsync_interval_ms"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace paonav::daemon
