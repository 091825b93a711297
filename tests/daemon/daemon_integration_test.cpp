// paonavd end to end on real sockets with the real host::Pipeline: staleness,
// malformed and oversized device messages, commands, the CLI against a
// running daemon, and resume after a kill.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <future>
#include <thread>

#include "paonav/common/atomic_file.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/daemon.h"
#include "paonav/daemon/state_store.h"
#include "paonav/host/tracking/tracking_reference.h"
#include "paonav/v1/command.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"
#include "paonav/testing/child_process.h"
#include "replay.h"
#include "test_support.h"
#include "tracking_state.h"
#include <nlohmann/json.hpp>
#include <sstream>

namespace paonav::daemon {
namespace {

using namespace test;
constexpr int kW = 320, kH = 180;

const std::string kPaonavd = std::string(PAONAV_BINARY_DIR) + "/host/daemon/paonavd";
const std::string kCli = std::string(PAONAV_BINARY_DIR) + "/tools/cli/paonav";

class RunningDaemon : public ::testing::Test {
 protected:
  // Hooks for fixtures that start from a saved state or another config.
  virtual void prepareState(const std::filesystem::path&) {}
  virtual void configure(DaemonConfig*) {}
  void SetUp() override {
    dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    prepareState(dir_ / "state");
    devices_ = std::make_unique<FakeDevices>(kW, kH);
    DaemonConfig c = fakeDevicesConfig(*devices_, dir_, kW, kH);
    c.staleTimeoutMs = 150;
    c.maxFrameBytes = 200 * 1024;
    configure(&c);
    auto d = Daemon::create(c);
    ASSERT_TRUE(d.ok()) << d.error().describe();
    daemon_ = std::move(d).value();
    thread_ = std::thread([this] { (void)daemon_->run(&stop_); });
    nav_.emplace(Subscriber::connect({daemon_->navEndpoint()}, {"nav"}).value());
    req_.emplace(Requester::connect(daemon_->commandEndpoint()).value());
  }
  void TearDown() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    daemon_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Pumps the fake devices and reads nav until pred holds (or the deadline).
  std::optional<v1::NavState> pumpUntil(const std::function<bool(const v1::NavState&)>& pred, double seconds = 5.0) {
    const TimeNs end = MonotonicClock::instance().now() + secToNs(seconds);
    while (MonotonicClock::instance().now() < end) {
      devices_->step();
      auto m = nav_->receive(2);
      if (!m.ok() || !*m) continue;
      v1::NavState n;
      if (!n.ParseFromString((*m)->payload)) continue;
      if (pred(n)) return n;
    }
    return std::nullopt;
  }
  v1::CommandReply command(const std::function<void(v1::Command*)>& fill) {
    v1::Command c;
    fill(&c);
    auto r = req_->request(c.SerializeAsString(), 3000);
    EXPECT_TRUE(r.ok());
    v1::CommandReply reply;
    if (r.ok()) {
      EXPECT_TRUE(reply.ParseFromString(*r));
    }
    return reply;
  }
  v1::StatusReply status() { return command([](v1::Command* c) { c->mutable_status(); }).status(); }

  // Runs the CLI on a thread while the devices keep publishing; returns exit code and stdout+stderr.
  std::pair<int, std::string> cli(const std::string& args) {
    const auto out = dir_ / "cli.out";
    const std::string cmd = kCli + " --plaintext --command-port " + std::to_string(portOf(daemon_->commandEndpoint())) +
                            " --nav-port " + std::to_string(portOf(daemon_->navEndpoint())) + " " + args + " >" +
                            out.string() + " 2>&1";
    auto f = std::async(std::launch::async, [cmd] { return std::system(cmd.c_str()); });
    while (f.wait_for(std::chrono::milliseconds(1)) != std::future_status::ready) {
      devices_->step();
      (void)nav_->receive(0);
    }
    const int st = f.get();
    return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, readFile(out).valueOr("")};
  }

  std::filesystem::path dir_;
  std::unique_ptr<FakeDevices> devices_;
  std::unique_ptr<Daemon> daemon_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::optional<Subscriber> nav_;
  std::optional<Requester> req_;
};

TEST_F(RunningDaemon, WithBothDevicesAliveItWaitsForCalibration) {
  auto n = pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; });
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
  EXPECT_TRUE(n->marker().connected());
  EXPECT_TRUE(n->tracker().connected());
  EXPECT_EQ(n->marker().device_id(), "marker-07");
  EXPECT_EQ(n->header().role(), v1::DEVICE_ROLE_HOST);
}

TEST_F(RunningDaemon, ASilentMarkerMakesTheOutputStaleWithin200Ms) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  devices_->imuOn = false;  // the marker goes silent; the tracker keeps streaming
  const TimeNs lastImu = devices_->lastImuSent;
  auto n = pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_STALE; }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
  EXPECT_NE(n->reason().find("marker"), std::string::npos) << n->reason();
  EXPECT_EQ(n->reason().find("tracker"), std::string::npos) << n->reason();
  EXPECT_FALSE(n->marker().connected());
  // The requirement: STALE within 200 ms of the loss (daemon's publish time, same clock).
  EXPECT_LE(nsToMs(n->header().publish_time_ns() - lastImu), 200.0);
  // And it recovers when the marker comes back.
  devices_->imuOn = true;
  EXPECT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
}

TEST_F(RunningDaemon, MalformedAndOversizedDeviceMessagesAreDroppedAndCounted) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  const auto before = status();
  auto& marker = devices_->marker();
  (void)marker.publish("imu", std::string("\xff\xff\xff garbage", 12));
  (void)marker.publish("imu", std::string(10000, '\x0a'));  // larger than input.max_imu_bytes
  v1::ImuSample bad;
  bad.mutable_header()->set_device_id("marker-07");
  bad.mutable_header()->set_session_id(42);
  bad.mutable_header()->set_sequence(1u << 30);
  toProto(Quat(2, 0, 0, 0), bad.mutable_q_r_i());  // not a unit quaternion
  (void)marker.publish("imu", bad);
  v1::CameraFrame huge;
  huge.set_width(kW);
  huge.set_height(kH);
  huge.set_stride(kW);
  huge.set_encoding(v1::PIXEL_ENCODING_GRAY8);
  huge.set_data(std::string(300 * 1024, '\0'));  // larger than input.max_frame_bytes
  // Frames are drained to the newest: inject each bad frame alone.
  devices_->framesOn = false;
  (void)devices_->tracker().publish("frame", huge);
  pumpUntil([](const v1::NavState&) { return false; }, 0.05);
  v1::CameraFrame lying;  // says 320x180 GRAY8 but carries 10 bytes
  lying.mutable_header()->set_device_id("tracker-01");
  lying.mutable_header()->set_session_id(42);
  lying.mutable_header()->set_sequence(1u << 30);
  lying.set_width(kW);
  lying.set_height(kH);
  lying.set_stride(kW);
  lying.set_encoding(v1::PIXEL_ENCODING_GRAY8);
  lying.set_data("0123456789");
  (void)devices_->tracker().publish("frame", lying);
  pumpUntil([](const v1::NavState&) { return false; }, 0.05);
  devices_->framesOn = true;
  // The daemon keeps running, the state does not change, the drops are counted.
  auto n = pumpUntil([&](const v1::NavState& s) {
    return s.marker().rejected() >= before.nav().marker().rejected() + 3 &&
           s.tracker().rejected() >= before.nav().tracker().rejected() + 2;
  });
  ASSERT_TRUE(n.has_value());
  EXPECT_NE(n->mode(), v1::NAV_MODE_FAULT);
  const auto after = status();
  EXPECT_FALSE(after.calibrated());
  EXPECT_FALSE(after.registered());
  EXPECT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED && s.marker().connected(); }));
}

TEST_F(RunningDaemon, ARestartedDeviceIsResynchronisedNotRejected) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  const auto before = status();
  devices_->restart();  // both fake devices: new session, sequence 1 again
  const uint64_t want = before.nav().marker().messages() + 50;
  auto n = pumpUntil([&](const v1::NavState& s) { return s.marker().messages() >= want; });
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ(n->marker().rejected(), before.nav().marker().rejected());
  EXPECT_EQ(n->tracker().rejected(), before.nav().tracker().rejected());
  EXPECT_EQ(n->mode(), v1::NAV_MODE_NOT_CALIBRATED);
  EXPECT_TRUE(n->marker().connected());
}

TEST_F(RunningDaemon, FramesOfAnotherSizeAreScaledOrRefused) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  const auto before = status();
  devices_->setFrameSize(kW * 3 / 2, kH * 3 / 2);  // same aspect: intrinsics scaled, frames used
  auto n = pumpUntil([&](const v1::NavState& s) { return s.tracker().messages() >= before.nav().tracker().messages() + 10; });
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ(n->tracker().rejected(), before.nav().tracker().rejected());
  EXPECT_TRUE(n->tracker().connected());
  devices_->setFrameSize(kW, kW);  // square: a crop, cannot be scaled
  n = pumpUntil([&](const v1::NavState& s) { return s.tracker().rejected() >= before.nav().tracker().rejected() + 5; });
  ASSERT_TRUE(n.has_value());
  // Refused frames change nothing but cannot keep the camera link up either.
  n = pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_STALE; }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_NE(n->reason().find("320x320"), std::string::npos) << n->reason();
  EXPECT_FALSE(status().calibrated());
}

TEST_F(RunningDaemon, CommandsAreAnsweredWithReasons) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  auto r = command([](v1::Command* c) { c->mutable_register_app(); });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_PRECONDITION_FAILED);
  r = command([](v1::Command* c) { c->mutable_reset(); });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_INVALID_ARGUMENT);
  EXPECT_EQ(r.argument(), "reset.scope");
  // Not a Command at all.
  auto raw = req_->request(std::string("\xff\xfe\xfd", 3), 3000);
  ASSERT_TRUE(raw.ok());
  v1::CommandReply bad;
  ASSERT_TRUE(bad.ParseFromString(*raw));
  EXPECT_EQ(bad.code(), v1::REPLY_CODE_INVALID_ARGUMENT);
  // Calibration over a blank camera image: collecting, but no pair.
  r = command([](v1::Command* c) { c->mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_START); });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_OK);
  pumpUntil([](const v1::NavState&) { return false; }, 0.3);
  r = command([](v1::Command* c) { c->mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_PROGRESS); });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_OK);
  EXPECT_FALSE(r.calibration_progress().marker_seen());
  EXPECT_EQ(r.calibration_progress().pairs(), 0u);
  const auto st = status();
  EXPECT_GT(st.nav().marker().messages(), 0u);
  EXPECT_EQ(st.state_dir(), (dir_ / "state").string());
}

TEST_F(RunningDaemon, TheCliTalksToIt) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  auto [rc, out] = cli("status");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("NOT_CALIBRATED"), std::string::npos) << out;
  std::tie(rc, out) = cli("register");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("PRECONDITION_FAILED"), std::string::npos) << out;
  std::tie(rc, out) = cli("target 40 95");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("set_target.anteversion_deg"), std::string::npos) << out;
  std::tie(rc, out) = cli("target 40 18");
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = cli("--json watch --count 3");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 3) << out;
  EXPECT_NE(out.find("\"target_radiographic\""), std::string::npos);
}

TEST(Cli, AnUnreachableDaemonIsATimeoutNotAHang) {
  const std::string port = std::to_string(unusedPort());
  for (const std::string sub : {"status", "watch --count 1", "register"}) {
    const auto t0 = std::chrono::steady_clock::now();
    const int st = std::system((kCli + " --plaintext --command-port " + port + " --nav-port " + port + " --timeout-ms 300 " + sub +
                                " >/dev/null 2>&1").c_str());
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(WIFEXITED(st));
    EXPECT_EQ(WEXITSTATUS(st), 3) << sub;
    EXPECT_LT(s, 10.0) << sub;  // returned (a hang would be killed by the test timeout)
  }
}

v1::StatusReply statusOf(int port) {
  auto req = Requester::connect("tcp://127.0.0.1:" + std::to_string(port));
  v1::Command c;
  c.mutable_status();
  // The child needs a moment to bind: retry for a few seconds.
  for (int i = 0; i < 50; ++i) {
    auto r = req->request(c.SerializeAsString(), 200);
    v1::CommandReply reply;
    if (r.ok() && reply.ParseFromString(*r)) return reply.status();
  }
  ADD_FAILURE() << "paonavd did not answer on port " << port;
  return {};
}

TEST(PaonavdProcess, AKilledDaemonResumesTrackingWithTheSameReference) {
  const auto dir = freshDir("resume");
  writeTrackingState(dir / "state");
  const auto saved = *readFile(dir / "state" / "tracking.json");
  const int navPort = unusedPort(), cmdPort = unusedPort();
  std::vector<std::string> argv{kPaonavd, "--intrinsics", writeIntrinsics(dir, kW, kH).string(), "--state-dir",
                                (dir / "state").string(), "--nav", "tcp://127.0.0.1:" + std::to_string(navPort),
                                "--command", "tcp://127.0.0.1:" + std::to_string(cmdPort), "--tracker",
                                "tcp://127.0.0.1:" + std::to_string(unusedPort()), "--marker",
                                "tcp://127.0.0.1:" + std::to_string(unusedPort()), "--tracker-control", "",
                                "--marker-control", "", "--plaintext"};
  for (int run = 0; run < 2; ++run) {
    auto d = paonav::testing::ChildProcess::start(argv, (dir / ("paonavd-" + std::to_string(run) + ".log")).string());
    ASSERT_TRUE(d.ok());
    const auto st = statusOf(cmdPort);
    ASSERT_TRUE(st.tracking()) << "run " << run;
    EXPECT_TRUE(st.tracking_reference().resumed());
    EXPECT_EQ(st.tracking_reference().side(), v1::HIP_SIDE_LEFT);
    EXPECT_NEAR(st.tracking_reference().reference().radiographic().inclination_deg(), 48.0, 1e-9);
    EXPECT_FALSE(st.nav().live());  // no devices: STALE, never live
    EXPECT_EQ(st.nav().mode(), v1::NAV_MODE_STALE);
    d->signal(SIGKILL);  // no chance to clean up
    ASSERT_TRUE(d->wait(std::chrono::milliseconds(5000)).has_value());
    EXPECT_EQ(*readFile(dir / "state" / "tracking.json"), saved);
  }
  std::filesystem::remove_all(dir);
}

TEST(PaonavdProcess, ACorruptStateFileDoesNotStopItAndSigtermStopsItCleanly) {
  const auto dir = freshDir("corrupt");
  writeTrackingState(dir / "state");
  ASSERT_TRUE(writeFileAtomic(dir / "state" / "tracking.json", "{ not json").ok());
  const int cmdPort = unusedPort();
  auto d = paonav::testing::ChildProcess::start({kPaonavd, "--intrinsics", writeIntrinsics(dir, kW, kH).string(), "--state-dir", (dir / "state").string(),
           "--nav", "tcp://127.0.0.1:*", "--command", "tcp://127.0.0.1:" + std::to_string(cmdPort), "--tracker",
           "tcp://127.0.0.1:1", "--marker", "tcp://127.0.0.1:1", "--tracker-control", "", "--marker-control", "", "--plaintext"},
          (dir / "paonavd.log").string());
  ASSERT_TRUE(d.ok());
  const auto st = statusOf(cmdPort);
  EXPECT_TRUE(st.calibrated());
  EXPECT_TRUE(st.registered());
  EXPECT_FALSE(st.tracking());
  const auto ws = d->stop();
  ASSERT_TRUE(ws.has_value());
  EXPECT_EQ(paonav::testing::ChildProcess::exitCode(*ws), 0);
  const auto log = d->log();
  EXPECT_NE(log.find("tracking.json"), std::string::npos) << log;
  std::filesystem::remove_all(dir);
}

TEST(PaonavdProcess, TellsSystemdItIsReadyAndPingsTheWatchdog) {
  const auto dir = freshDir("notify");
  const std::string sock = (dir / "notify.sock").string();
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", sock.c_str());
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  timeval tv{0, 200000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  // The child inherits the environment systemd would give it.
  setenv("NOTIFY_SOCKET", sock.c_str(), 1);
  setenv("WATCHDOG_USEC", "400000", 1);
  auto d = paonav::testing::ChildProcess::start(
      {kPaonavd, "--intrinsics", writeIntrinsics(dir, kW, kH).string(), "--state-dir", (dir / "state").string(), "--nav",
       "tcp://127.0.0.1:*", "--command", "tcp://127.0.0.1:*", "--tracker", "tcp://127.0.0.1:1", "--marker",
       "tcp://127.0.0.1:1", "--tracker-control", "", "--marker-control", "", "--plaintext"},
      (dir / "paonavd.log").string());
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  ASSERT_TRUE(d.ok());
  std::string all;
  int watchdogs = 0;
  for (int i = 0; i < 30 && watchdogs < 3; ++i) {
    char buf[512];
    const ssize_t n = recv(fd, buf, sizeof(buf) - 1, 0);
    if (n <= 0) continue;
    const std::string msg(buf, static_cast<size_t>(n));
    all += msg + "|";
    if (msg.find("WATCHDOG=1") != std::string::npos) ++watchdogs;
  }
  EXPECT_NE(all.find("READY=1"), std::string::npos) << all;
  EXPECT_LT(all.find("READY=1"), all.find("WATCHDOG=1")) << all;
  EXPECT_GE(watchdogs, 3) << all;
  EXPECT_NE(all.find("STATUS="), std::string::npos) << all;
  d->signal(SIGTERM);
  ASSERT_TRUE(d->wait(std::chrono::milliseconds(5000)).has_value());
  bool stopping = false;
  for (int i = 0; i < 50 && !stopping; ++i) {
    char buf[512];
    const ssize_t n = recv(fd, buf, sizeof(buf) - 1, 0);
    if (n > 0 && std::string(buf, static_cast<size_t>(n)).find("STOPPING=1") != std::string::npos) stopping = true;
  }
  EXPECT_TRUE(stopping);
  close(fd);
  std::filesystem::remove_all(dir);
}

TEST(PaonavdProcess, BadConfigurationIsAOneLineErrorNamingTheKey) {
  const auto dir = freshDir("badcfg");
  ASSERT_TRUE(writeFileAtomic(dir / "p.toml", "[input]\nstale_timeout_ms = \"soon\"\n").ok());
  const auto out = dir / "err";
  const int st = std::system((kPaonavd + " --config " + (dir / "p.toml").string() + " 2>" + out.string()).c_str());
  EXPECT_NE(WEXITSTATUS(st), 0);
  EXPECT_NE(readFile(out).valueOr("").find("input.stale_timeout_ms"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_F(RunningDaemon, StateChangingCommandsAreAuditedPollingIsNot) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  auto r = command([](v1::Command* c) {
    c->set_request_id(77);
    c->mutable_set_target()->set_inclination_deg(40);
    c->mutable_set_target()->set_anteversion_deg(18);
  });
  ASSERT_EQ(r.code(), v1::REPLY_CODE_OK);
  r = command([](v1::Command* c) {
    c->set_request_id(78);
    c->mutable_register_app();
  });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_PRECONDITION_FAILED);
  (void)status();
  ASSERT_TRUE(req_->request(std::string("\xff\xfe\xfd", 3), 3000).ok());
  const auto entries = auditEntries(dir_ / "state" / "audit" / "audit.jsonl");
  const nlohmann::json* target = nullptr;
  const nlohmann::json* reg = nullptr;
  bool malformed = false;
  for (const auto& e : entries) {
    ASSERT_FALSE(e.is_discarded());
    EXPECT_NE(e.value("command", ""), "status");
    if (e["kind"] == "command" && e["request_id"] == 77) target = &e;
    if (e["kind"] == "command" && e["request_id"] == 78) reg = &e;
    if (e["kind"] == "command_malformed") malformed = true;
  }
  ASSERT_NE(target, nullptr);
  EXPECT_EQ((*target)["command"], "set_target");
  EXPECT_EQ((*target)["reply"], "REPLY_CODE_OK");
  EXPECT_TRUE(target->contains("key_id"));
  EXPECT_TRUE(target->contains("peer"));
  EXPECT_TRUE((*target)["old"]["target"].is_null());
  EXPECT_DOUBLE_EQ((*target)["new"]["target"]["inclination_deg"].get<double>(), 40.0);
  EXPECT_DOUBLE_EQ((*target)["request"]["set_target"]["anteversion_deg"].get<double>(), 18.0);
  ASSERT_NE(reg, nullptr);
  EXPECT_EQ((*reg)["reply"], "REPLY_CODE_PRECONDITION_FAILED");
  EXPECT_TRUE((*reg)["new"].empty());  // refused: nothing changed
  EXPECT_TRUE(malformed);
}

class DaemonWithUnwritableAudit : public RunningDaemon {
 protected:
  void configure(DaemonConfig* c) override {
    ASSERT_TRUE(writeFileAtomic(dir_ / "not-a-dir", "x").ok());
    c->auditFile = dir_ / "not-a-dir" / "audit.jsonl";
  }
};

TEST_F(DaemonWithUnwritableAudit, AnAuditWriteFailureDoesNotStopNavigation) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  const auto r = command([](v1::Command* c) { c->mutable_set_target()->set_inclination_deg(40); });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_OK);
  const auto n = pumpUntil([](const v1::NavState& s) { return s.has_target(); });
  ASSERT_TRUE(n.has_value());  // still publishing, with the new target
  stop_ = true;
  thread_.join();
  EXPECT_GE(daemon_->auditLog().failures(), 1u);
}

class ResumedTrackingDaemon : public RunningDaemon {
 protected:
  void prepareState(const std::filesystem::path& dir) override { writeTrackingState(dir); }
};

TEST_F(ResumedTrackingDaemon, TheCliNeedsForceToResetWhileTracking) {
  ASSERT_TRUE(status().tracking());
  auto [rc, out] = cli("reset");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  EXPECT_TRUE(status().tracking());
  std::tie(rc, out) = cli("track");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  std::tie(rc, out) = cli("reset --force");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_FALSE(status().tracking());
  EXPECT_TRUE(status().registered());
  bool audited = false;
  for (const auto& e : auditEntries(dir_ / "state" / "audit" / "audit.jsonl")) {
    if (e["kind"] != "command" || e["reply"] != "REPLY_CODE_OK" || e["command"] != "reset RESET_SCOPE_TRACKING") continue;
    audited = e["force"] == true && e["old"]["t0"]["side"] == "left" && e["new"]["t0"].is_null();
  }
  EXPECT_TRUE(audited);
}

TEST(PaonavdProcess, ATamperedStateFileIsRefusedAtStartWithAWarning) {
  const auto dir = freshDir("tampered");
  writeTrackingState(dir / "state");
  std::string text = *readFile(dir / "state" / "tracking.json");
  const auto at = text.find("\"native_inclination_deg\": 48");
  ASSERT_NE(at, std::string::npos) << text;
  text[at + std::string("\"native_inclination_deg\": 4").size()] = '9';
  ASSERT_TRUE(writeFileAtomic(dir / "state" / "tracking.json", text).ok());
  const int cmdPort = unusedPort();
  auto d = paonav::testing::ChildProcess::start(
      {kPaonavd, "--intrinsics", writeIntrinsics(dir, kW, kH).string(), "--state-dir", (dir / "state").string(), "--nav",
       "tcp://127.0.0.1:*", "--command", "tcp://127.0.0.1:" + std::to_string(cmdPort), "--tracker", "tcp://127.0.0.1:1",
       "--marker", "tcp://127.0.0.1:1", "--tracker-control", "", "--marker-control", "", "--plaintext"},
      (dir / "paonavd.log").string());
  ASSERT_TRUE(d.ok());
  const auto st = statusOf(cmdPort);
  EXPECT_TRUE(st.registered());
  EXPECT_FALSE(st.tracking());
  ASSERT_TRUE(d->stop().has_value());
  const auto log = d->log();
  EXPECT_NE(log.find("state_refused"), std::string::npos) << log;
  EXPECT_NE(log.find("integrity tag does not match"), std::string::npos) << log;
  bool audited = false;
  for (const auto& e : auditEntries(dir / "state" / "audit" / "audit.jsonl"))
    if (e["kind"] == "state_refused") audited = true;
  EXPECT_TRUE(audited);
  std::filesystem::remove_all(dir);
}

// Recording in the running daemon: a run with the fake devices (frames, IMU,
// commands, timer publishes while the IMU is silent) replays to the same
// nav states; an unwritable directory is a health warning, never a stop.
TEST_F(RunningDaemon, ItsRecordingReplaysToTheSameNavStates) {
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }));
  EXPECT_EQ(command([](v1::Command* c) { c->mutable_set_target()->set_inclination_deg(40); }).code(), v1::REPLY_CODE_OK);
  (void)status();
  devices_->imuOn = false;  // the timer publishes STALE
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_STALE; }));
  devices_->imuOn = true;
  int after = 0;
  ASSERT_TRUE(pumpUntil([&](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED && ++after > 100; }));
  stop_ = true;
  thread_.join();
  const auto file = daemon_->recorder()->currentFile();
  daemon_.reset();  // writes what is queued
  record::ReplayOptions o;
  o.recording = file.string();
  o.workDir = (dir_ / "replay").string();
  auto r = record::runReplay(o);
  ASSERT_TRUE(r.ok()) << r.error().describe();
  EXPECT_TRUE(r->identicalRun()) << record::describe(*r);
  EXPECT_EQ(r->replayedNav, r->recordedNav) << "a clean stop records every output";
  EXPECT_GT(r->recordedNav, 100u);
  std::cout << record::describe(*r);
  // And it can fail: another stale timeout is another output.
  o.set = {"input.stale_timeout_ms=1000"};
  auto changed = record::runReplay(o);
  ASSERT_TRUE(changed.ok()) << changed.error().describe();
  EXPECT_GT(changed->modeMismatches, 0u) << record::describe(*changed);
}

class DaemonWithUnwritableRecording : public RunningDaemon {
 protected:
  void configure(DaemonConfig* c) override {
    ASSERT_TRUE(writeFileAtomic(dir_ / "not-a-dir", "x").ok());
    c->recording.directory = dir_ / "not-a-dir" / "recordings";
    c->healthPeriodS = 0.2;
  }
};

TEST_F(DaemonWithUnwritableRecording, IsAHealthWarningAndAnAuditEntryNeverAStop) {
  auto health = Subscriber::connect({daemon_->navEndpoint()}, {"health"});
  ASSERT_TRUE(health.ok());
  std::optional<v1::DeviceHealth> warned;
  const TimeNs end = MonotonicClock::instance().now() + secToNs(5);
  while (!warned && MonotonicClock::instance().now() < end) {
    devices_->step();
    (void)nav_->receive(0);
    auto m = health->receive(2);
    if (!m.ok() || !*m) continue;
    v1::DeviceHealth h;
    if (h.ParseFromString((*m)->payload) && h.message().find("recording: ") != std::string::npos) warned = h;
  }
  ASSERT_TRUE(warned.has_value()) << "no health message named the recording problem";
  EXPECT_NE(warned->message().find("not-a-dir"), std::string::npos) << warned->message();
  EXPECT_NE(warned->level(), v1::HEALTH_LEVEL_OK);
  EXPECT_GT(warned->counters().at("recording_dropped"), 0u);
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_NOT_CALIBRATED; }))
      << "navigation goes on";
  stop_ = true;
  thread_.join();
  bool audited = false;
  for (const auto& e : auditEntries(dir_ / "state" / "audit" / "audit.jsonl"))
    if (e["kind"] == "recording_failed") audited = true;
  EXPECT_TRUE(audited);
}

}  // namespace
}  // namespace paonav::daemon
