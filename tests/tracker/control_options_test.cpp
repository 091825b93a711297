// The control socket's clock echo, and the tracker's options (config file
// keys, --size, validation).

#include <gtest/gtest.h>

#include "paonav/common/config.h"
#include "paonav/common/transport.h"
#include "paonav/tracker/control_server.h"
#include "paonav/tracker/tracker_app.h"
#include "paonav/v1/device.pb.h"

namespace paonav::tracker {
namespace {

TEST(ControlServerTest, EchoesAClockProbeWithDeviceTimes) {
  ManualClock clock(1'000'000);
  auto server = ControlServer::bind("tcp://127.0.0.1:*", "tracker-xy", 99, clock);
  ASSERT_TRUE(server.ok()) << server.error().describe();
  v1::DeviceRequest req;
  req.mutable_clock_probe()->set_probe_id(17);
  req.mutable_clock_probe()->set_host_send_ns(123);
  clock.set(2'000'000);
  v1::DeviceReply reply;
  ASSERT_TRUE(reply.ParseFromString((*server)->handle(req.SerializeAsString(), 1'500'000)));
  ASSERT_TRUE(reply.has_clock_echo());
  EXPECT_EQ(reply.clock_echo().probe_id(), 17u);
  EXPECT_EQ(reply.clock_echo().host_send_ns(), 123);
  EXPECT_EQ(reply.clock_echo().device_receive_ns(), 1'500'000);
  EXPECT_EQ(reply.clock_echo().device_send_ns(), 2'000'000);
  EXPECT_EQ(reply.clock_echo().device_id(), "tracker-xy");
  EXPECT_EQ(reply.clock_echo().session_id(), 99u);
}

TEST(ControlServerTest, AnswersGarbageAndEmptyRequestsWithAnError) {
  ManualClock clock;
  auto server = ControlServer::bind("tcp://127.0.0.1:*", "t", 1, clock);
  ASSERT_TRUE(server.ok());
  for (const std::string& bad : {std::string("\xff\xff\xff garbage"), std::string()}) {
    v1::DeviceReply reply;
    ASSERT_TRUE(reply.ParseFromString((*server)->handle(bad, 0)));
    EXPECT_FALSE(reply.error().empty());
  }
  EXPECT_EQ((*server)->errors(), 2u);
}

TEST(ControlServerTest, ServesProbesOverTheSocket) {
  auto server = ControlServer::bind("tcp://127.0.0.1:*", "tracker-01", 5, MonotonicClock::instance());
  ASSERT_TRUE(server.ok());
  (*server)->start();
  auto req = Requester::connect((*server)->endpoint());
  ASSERT_TRUE(req.ok());
  v1::DeviceRequest probe;
  probe.mutable_clock_probe()->set_probe_id(3);
  const TimeNs t1 = MonotonicClock::instance().now();
  probe.mutable_clock_probe()->set_host_send_ns(t1);
  auto answer = req->request(probe.SerializeAsString(), 2000);
  ASSERT_TRUE(answer.ok()) << answer.error().describe();
  const TimeNs t4 = MonotonicClock::instance().now();
  v1::DeviceReply reply;
  ASSERT_TRUE(reply.ParseFromString(*answer));
  ASSERT_TRUE(reply.has_clock_echo());
  // Same machine, same clock: t1 <= t2 <= t3 <= t4.
  EXPECT_LE(t1, reply.clock_echo().device_receive_ns());
  EXPECT_LE(reply.clock_echo().device_receive_ns(), reply.clock_echo().device_send_ns());
  EXPECT_LE(reply.clock_echo().device_send_ns(), t4);
  (*server)->stop();
  EXPECT_EQ((*server)->requests(), 1u);
}

TEST(TrackerOptionsTest, ParsesSizes) {
  int w = 0, h = 0;
  ASSERT_TRUE(parseSize("1280x720", &w, &h).ok());
  EXPECT_EQ(w, 1280);
  EXPECT_EQ(h, 720);
  EXPECT_FALSE(parseSize("1280", &w, &h).ok());
  EXPECT_FALSE(parseSize("1280x720x3", &w, &h).ok());
  EXPECT_FALSE(parseSize("8x8", &w, &h).ok());
  EXPECT_FALSE(parseSize("641x480", &w, &h).ok());
  EXPECT_FALSE(parseSize("axb", &w, &h).ok());
}

TEST(TrackerOptionsTest, ReadsEveryConfigKey) {
  auto doc = parseToml(R"(
device_id = "tracker-07"
[camera]
source = "libcamera:/base/soc/i2c0mux/i2c@1/imx708@1a"
size = "640x480"
fps = 60
exposure_us = 4000
analogue_gain = 4.0
buffer_count = 6
autofocus = "manual"
lens_position = 6.5
[encoding]
format = "raw"
jpeg_quality = 80
jpeg_threads = 4
[network]
publish = "tcp://*:6000"
control = "tcp://*:6002"
[sim]
epoch_ns = 42
[images]
loop = true
resize = true
[log]
level = "debug"
)",
                       "<test>");
  ASSERT_TRUE(doc.ok());
  auto o = readTrackerConfig(*doc);
  ASSERT_TRUE(o.ok()) << o.error().describe();
  EXPECT_EQ(o->deviceId, "tracker-07");
  EXPECT_EQ(o->camera, "libcamera:/base/soc/i2c0mux/i2c@1/imx708@1a");
  EXPECT_EQ(o->source.width, 640);
  EXPECT_EQ(o->source.height, 480);
  EXPECT_DOUBLE_EQ(o->source.fps, 60);
  EXPECT_EQ(o->source.exposureUs, 4000);
  EXPECT_DOUBLE_EQ(o->source.analogueGain, 4.0);
  EXPECT_EQ(o->source.bufferCount, 6);
  EXPECT_EQ(o->source.autofocus, "manual");
  EXPECT_DOUBLE_EQ(o->source.lensPosition, 6.5);
  EXPECT_EQ(o->encoding, Encoding::kRaw);
  EXPECT_EQ(o->jpegQuality, 80);
  EXPECT_EQ(o->jpegThreads, 4);
  EXPECT_EQ(o->publish, "tcp://*:6000");
  EXPECT_EQ(o->control, "tcp://*:6002");
  EXPECT_EQ(o->simEpochNs, 42);
  EXPECT_TRUE(o->imagesLoop);
  EXPECT_TRUE(o->imagesResize);
  EXPECT_EQ(o->logLevel, "debug");
}

TEST(TrackerOptionsTest, TheShippedExampleConfigIsValid) {
  auto doc = loadToml(std::string(PAONAV_SOURCE_DIR) + "/deploy/config/tracker.toml");
  ASSERT_TRUE(doc.ok()) << doc.error().describe();
  auto o = readTrackerConfig(*doc);
  ASSERT_TRUE(o.ok()) << o.error().describe();
  // The example documents the defaults.
  const TrackerOptions d;
  EXPECT_EQ(o->camera, d.camera);
  EXPECT_EQ(o->source.width, d.source.width);
  EXPECT_DOUBLE_EQ(o->source.fps, d.source.fps);
  EXPECT_EQ(o->jpegQuality, d.jpegQuality);
  EXPECT_EQ(o->jpegThreads, d.jpegThreads);
  EXPECT_EQ(o->publish, d.publish);
  EXPECT_EQ(o->control, d.control);
  EXPECT_EQ(o->deviceId, d.deviceId);
}

TEST(TrackerOptionsTest, UnknownKeysAndBadValuesNameTheKey) {
  auto typo = parseToml("[camera]\nfsp = 30\n", "<typo>");
  ASSERT_TRUE(typo.ok());
  auto r1 = readTrackerConfig(*typo);
  ASSERT_FALSE(r1.ok());
  EXPECT_NE(r1.error().message.find("camera.fsp"), std::string::npos) << r1.error().message;
  auto bad = parseToml("[encoding]\njpeg_quality = 150\n", "<bad>");
  auto r2 = readTrackerConfig(*bad);
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.error().message.find("encoding.jpeg_quality"), std::string::npos) << r2.error().message;
  auto threads = parseToml("[encoding]\njpeg_threads = 0\n", "<threads>");
  auto r4 = readTrackerConfig(*threads);
  ASSERT_FALSE(r4.ok());
  EXPECT_NE(r4.error().message.find("encoding.jpeg_threads"), std::string::npos) << r4.error().message;
  auto size = parseToml("[camera]\nsize = \"huge\"\n", "<size>");
  auto r3 = readTrackerConfig(*size);
  ASSERT_FALSE(r3.ok());
  EXPECT_NE(r3.error().message.find("camera.size"), std::string::npos) << r3.error().message;
}

TEST(TrackerOptionsTest, ValidatesTheCameraSpec) {
  TrackerOptions o;
  for (const char* ok : {"sim", "sim:/tmp/s.toml", "libcamera", "libcamera:0", "images:/tmp/x"}) {
    o.camera = ok;
    EXPECT_TRUE(validateOptions(o).ok()) << ok;
  }
  for (const char* bad : {"", "webcam", "images:", "simulator"}) {
    o.camera = bad;
    EXPECT_FALSE(validateOptions(o).ok()) << bad;
  }
}

TEST(FrameSourceFactoryTest, ImagesFromAMissingPathFailClearly) {
  TrackerOptions o;
  o.camera = "images:/nonexistent/paonav/frames";
  auto src = createFrameSource(o, MonotonicClock::instance());
  ASSERT_FALSE(src.ok());
  EXPECT_TRUE(src.error().code == ErrorCode::kNotFound || src.error().code == ErrorCode::kUnsupported);
}

TEST(TrackerOptionsTest, CameraModeTimingAndWatchdogKeys) {
  auto doc = parseToml("[camera]\nsensor_mode = \"2304x1296:10\"\nrow_time_ns = 13900.5\nstall_frames = 20\n", "<t>");
  ASSERT_TRUE(doc.ok());
  auto o = readTrackerConfig(*doc);
  ASSERT_TRUE(o.ok()) << o.error().describe();
  EXPECT_EQ(o->source.sensorMode, "2304x1296:10");
  EXPECT_DOUBLE_EQ(o->source.rowTimeNs, 13900.5);
  EXPECT_EQ(o->source.stallFrames, 20);
  // Defaults: libcamera's mode choice, estimated row time, fixed focus.
  const TrackerOptions d;
  EXPECT_EQ(d.source.sensorMode, "");
  EXPECT_EQ(d.source.rowTimeNs, 0.0);
  EXPECT_EQ(d.source.autofocus, "manual");
  EXPECT_GT(d.source.lensPosition, 0.0);
  for (const char* bad : {"[camera]\nsensor_mode = \"2304x1296\"\n", "[camera]\nsensor_mode = \"2304x1296:10x\"\n",
                          "[camera]\nstall_frames = 1\n", "[camera]\nrow_time_ns = -1\n"}) {
    auto b = parseToml(bad, "<bad>");
    ASSERT_TRUE(b.ok());
    auto r = readTrackerConfig(*b);
    EXPECT_FALSE(r.ok()) << bad;
  }
  TrackerOptions v;
  v.source.sensorMode = "4608x2592";
  EXPECT_FALSE(validateOptions(v).ok());
}

}  // namespace
}  // namespace paonav::tracker
