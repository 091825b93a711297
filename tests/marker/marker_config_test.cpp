// Options from TOML, the shipped example config, the wire messages and the
// control socket's request handler.
#include <gtest/gtest.h>

#include "paonav/common/clock.h"
#include "paonav/marker/marker_messages.h"
#include "paonav/marker/marker_options.h"

namespace paonav::marker {
namespace {

TEST(MarkerConfig, DefaultsMatchTheWireContract) {
  const MarkerOptions o;
  EXPECT_EQ(o.publish, "tcp://*:5551");
  EXPECT_EQ(o.control, "tcp://*:5553");
  EXPECT_EQ(o.deviceId, "marker-01");
  EXPECT_EQ(o.driver.address, 0x28);
  EXPECT_EQ(o.driver.mode, bno055::OprMode::kImu);
  EXPECT_FALSE(o.simulated());
}

TEST(MarkerConfig, ReadsEveryKind) {
  auto doc = parseToml(R"(
device_id = "marker-07"
[i2c]
device = "sim"
address = 0x29
[imu]
mode = "ndof"
placement = "P2"
calibration_profile = "/tmp/p.toml"
[gpio]
chip = "sim"
led_line = 5
button_bias = "pull-down"
debounce_ms = 50
[network]
publish = "tcp://127.0.0.1:6000"
)", "<t>");
  ASSERT_TRUE(doc.ok());
  MarkerOptions o;
  auto st = applyConfig(*doc, &o);
  ASSERT_TRUE(st.ok()) << st.error().describe();
  EXPECT_EQ(o.deviceId, "marker-07");
  EXPECT_TRUE(o.simulated());
  EXPECT_EQ(o.driver.address, 0x29);
  EXPECT_EQ(o.driver.mode, bno055::OprMode::kNdof);
  EXPECT_EQ(o.driver.remap.configRegister(), 0x24);
  EXPECT_EQ(o.driver.remap.signRegister(), 0x06);
  EXPECT_EQ(o.driver.profilePath, "/tmp/p.toml");
  EXPECT_EQ(o.gpio.ledLine, 5);
  EXPECT_EQ(o.gpio.buttonBias, gpio::Bias::kPullDown);
  EXPECT_EQ(o.gpio.debounce, 50 * kNsPerMs);
  EXPECT_EQ(o.publish, "tcp://127.0.0.1:6000");
  EXPECT_EQ(o.control, "tcp://*:5553");
}

TEST(MarkerConfig, ErrorsNameTheKey) {
  auto check = [](const std::string& text, const std::string& key) {
    auto doc = parseToml(text, "marker.toml");
    ASSERT_TRUE(doc.ok());
    MarkerOptions o;
    auto st = applyConfig(*doc, &o);
    ASSERT_FALSE(st.ok()) << text;
    EXPECT_NE(st.error().message.find(key), std::string::npos) << st.error().message;
  };
  check("[imu]\nmode = \"amg\"\n", "imu.mode");
  check("[imu]\naxis_remap = [\"x\", \"x\", \"z\"]\n", "imu.axis_remap");
  check("[imu]\naxis_remap = [\"x\", \"y\", \"z\"]\nplacement = \"P1\"\n", "imu.placement");
  check("[i2c]\naddress = 0x30\n", "i2c.address");
  check("[gpio]\nled_line = 22\n", "gpio.led_line");
  check("[imu]\nrate_hz_typo = 3\n", "rate_hz_typo");
}

TEST(MarkerConfig, TheShippedExampleIsCompleteAndValid) {
  auto doc = loadToml(std::string(PAONAV_SOURCE_DIR) + "/deploy/config/marker.toml");
  ASSERT_TRUE(doc.ok()) << doc.error().describe();
  MarkerOptions o;
  auto st = applyConfig(*doc, &o);
  ASSERT_TRUE(st.ok()) << st.error().describe();
  // The example states the defaults: reading it changes nothing that matters.
  const MarkerOptions d;
  EXPECT_EQ(o.publish, d.publish);
  EXPECT_EQ(o.control, d.control);
  EXPECT_EQ(o.driver.mode, d.driver.mode);
  EXPECT_EQ(o.driver.remap, d.driver.remap);
  EXPECT_EQ(o.driver.rateHz, d.driver.rateHz);
  EXPECT_EQ(o.gpio.debounce, d.gpio.debounce);
}

TEST(MarkerConfig, CommandLineParsers) {
  EXPECT_EQ(parseAddress("0x28").value(), 0x28);
  EXPECT_EQ(parseAddress("41").value(), 0x29);
  EXPECT_FALSE(parseAddress("0x30").ok());
  EXPECT_FALSE(parseAddress("zz").ok());
  EXPECT_EQ(parseFusionMode("imuplus").value(), bno055::OprMode::kImu);
  EXPECT_FALSE(parseFusionMode("compass").ok());
}

TEST(ControlHandler, EchoesClockProbesWithReceiveAndSendTimes) {
  ManualClock clock(5000);
  v1::DeviceRequest req;
  req.mutable_clock_probe()->set_probe_id(42);
  req.mutable_clock_probe()->set_host_send_ns(1234);
  const std::string bytes = handleDeviceRequest(req.SerializeAsString(), 4000, clock, "marker-09", 77);
  v1::DeviceReply reply;
  ASSERT_TRUE(reply.ParseFromString(bytes));
  ASSERT_TRUE(reply.has_clock_echo());
  EXPECT_EQ(reply.clock_echo().probe_id(), 42u);
  EXPECT_EQ(reply.clock_echo().host_send_ns(), 1234);
  EXPECT_EQ(reply.clock_echo().device_receive_ns(), 4000);
  EXPECT_EQ(reply.clock_echo().device_send_ns(), 5000);
  EXPECT_EQ(reply.clock_echo().device_id(), "marker-09");
  EXPECT_EQ(reply.clock_echo().session_id(), 77u);
}

TEST(ControlHandler, AnswersGarbageAndEmptyRequestsWithAnError) {
  ManualClock clock(0);
  v1::DeviceReply reply;
  ASSERT_TRUE(reply.ParseFromString(handleDeviceRequest("\xff\xff\xff", 0, clock, "m", 1)));
  EXPECT_FALSE(reply.error().empty());
  ASSERT_TRUE(reply.ParseFromString(handleDeviceRequest("", 0, clock, "m", 1)));
  EXPECT_FALSE(reply.error().empty());
}

TEST(HealthMessage, LevelFollowsStateRateAndTrouble) {
  HealthInputs in;
  in.state = bno055::DriverState::kStreaming;
  in.calibrated = true;
  in.rateHz = 100;
  EXPECT_EQ(healthLevel(in), v1::HEALTH_LEVEL_OK);
  in.recentTrouble = true;
  EXPECT_EQ(healthLevel(in), v1::HEALTH_LEVEL_DEGRADED);
  in.recentTrouble = false;
  in.rateHz = 80;
  EXPECT_EQ(healthLevel(in), v1::HEALTH_LEVEL_DEGRADED);
  in.state = bno055::DriverState::kRecover;
  EXPECT_EQ(healthLevel(in), v1::HEALTH_LEVEL_FAULT);
  in.counters["i2c_nacks"] = 3;
  v1::DeviceHealth h;
  fillHealth(in, &h);
  EXPECT_EQ(h.state(), "recovering");
  EXPECT_EQ(h.counters().at("i2c_nacks"), 3u);
}

}  // namespace
}  // namespace paonav::marker
