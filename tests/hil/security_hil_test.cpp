// hil 6 (issue 11, DESIGN §7): the links of the real programs are CURVE with
// keys generated for the run. Nobody without a key on paonavd's allow-list
// sees the nav stream, a watch-only key cannot command, and a process that
// takes over a device's port without the device's key gets no sample in,
// and is not mistaken for a silent device: the failed handshake is the
// link's reason and an audit entry.
#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <zmq.hpp>

#include "hil_checks.h"
#include "paonav/common/atomic_file.h"
#include "paonav/common/curve_keys.h"
#include "paonav/common/proto_util.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/imu.pb.h"

namespace paonav::hil {
namespace {

const MonotonicClock& clk() { return MonotonicClock::instance(); }

HilOptions options(const std::string& name) {
  HilOptions o;
  o.name = name;
  o.size = "640x360";  // the camera path is not under test: spare the cores
  o.fps = 15;
  return o;
}

// Waits (up to timeoutS) until the newest nav state satisfies `pred`.
template <typename Pred>
std::optional<v1::NavState> waitForNav(const LoopbackSystem& s, double timeoutS, Pred pred) {
  const TimeNs until = clk().now() + secToNs(timeoutS);
  while (clk().now() < until) {
    const auto nav = s.nav();
    if (!nav.empty() && pred(nav.back().nav)) return nav.back().nav;
    clk().sleepUntil(clk().now() + msToNs(50));
  }
  return std::nullopt;
}

int countNav(Subscriber& sub, double seconds) {
  int n = 0;
  const TimeNs until = clk().now() + secToNs(seconds);
  while (clk().now() < until) {
    auto m = sub.receive(20);
    n += m.ok() && *m;
  }
  return n;
}

TEST(SecurityHil, OnlyAllowListedKeysSeeTheNavStreamAndOnlyCommandKeysCommand) {
  auto sys = LoopbackSystem::start(options("security-clients"));
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;
  ASSERT_TRUE(waitForNav(s, 15, [](const v1::NavState& n) { return n.marker().connected() && n.tracker().connected(); }))
      << "the hil-watch key receives nothing\n" << s.logs();

  // The command key is admitted, authenticated by name, and sees every link encrypted.
  v1::Command status;
  status.mutable_status();
  auto ok = s.command(status);
  ASSERT_TRUE(ok.ok()) << ok.error().describe() << "\n" << s.logs();
  ASSERT_TRUE(ok->has_status());
  EXPECT_EQ(ok->status().client_key_id(), "hil-command");
  EXPECT_TRUE(ok->status().nav_encrypted());
  EXPECT_TRUE(ok->status().command_encrypted());
  EXPECT_TRUE(ok->status().nav().tracker().encrypted());
  EXPECT_TRUE(ok->status().nav().marker().encrypted());

  // A watch-only key cannot send anything to the command port: not status, not reset.
  auto watchOptions = s.clientOptions("hil-watch");
  ASSERT_TRUE(watchOptions.ok());
  auto commandOptions = s.clientOptions("hil-command");
  ASSERT_TRUE(commandOptions.ok());
  // The command endpoint is the one the test's own requester uses.
  const std::string commandEndpoint = s.commandEndpoint();
  for (const char* what : {"status", "reset"}) {
    auto req = Requester::connect(commandEndpoint, *watchOptions);
    ASSERT_TRUE(req.ok());
    v1::Command c;
    if (std::string(what) == "status") c.mutable_status();
    else c.mutable_reset()->set_scope(v1::RESET_SCOPE_ALL);
    auto r = req->request(c.SerializeAsString(), 1500);
    ASSERT_FALSE(r.ok()) << what << " from a watch key was answered";
    EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  }
  {
    auto req = Requester::connect(commandEndpoint, SocketOptions{});
    ASSERT_TRUE(req.ok());
    auto r = req->request(status.SerializeAsString(), 1000);
    EXPECT_FALSE(r.ok()) << "a plaintext client was answered";
  }

  // Subscribers without a key, or with a key nobody allowed, receive nothing.
  auto stranger = generateCurveKeys();
  ASSERT_TRUE(stranger.ok());
  SocketOptions strangerOptions;
  strangerOptions.curve = *stranger;
  strangerOptions.curve->serverKey = watchOptions->curve->serverKey;
  auto plain = Subscriber::connect({s.navEndpoint()}, {"nav"});
  auto unknown = Subscriber::connect({s.navEndpoint()}, {"nav"}, strangerOptions);
  auto watcher = Subscriber::connect({s.navEndpoint()}, {"nav"}, *watchOptions);
  ASSERT_TRUE(plain.ok() && unknown.ok() && watcher.ok());
  const int watched = countNav(*watcher, 1.5);
  const int plainGot = countNav(*plain, 0.5), unknownGot = countNav(*unknown, 0.5);
  EXPECT_GT(watched, 0) << s.logs();
  EXPECT_EQ(plainGot, 0);
  EXPECT_EQ(unknownGot, 0);

  // Every refusal is counted in paonavd's health and logged as a security event.
  auto health = Subscriber::connect({s.navEndpoint()}, {"health"}, *watchOptions);
  ASSERT_TRUE(health.ok());
  uint64_t refused = 0;
  const TimeNs until = clk().now() + secToNs(4);
  while (clk().now() < until && refused < 3) {
    auto m = health->receive(100);
    if (!m.ok() || !*m) continue;
    v1::DeviceHealth h;
    if (h.ParseFromString((*m)->payload) && h.counters().count("keys_refused")) refused = h.counters().at("keys_refused");
  }
  EXPECT_GE(refused, 3u) << "watch key on command (twice) and the stranger on nav";
  const std::string log = s.daemon().log();
  EXPECT_NE(log.find("refused_key"), std::string::npos) << log;
  EXPECT_NE(log.find("hil-watch"), std::string::npos) << "the refused watch key is named\n" << log;
  // The command key still works after all that.
  auto again = s.command(status);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->code(), v1::REPLY_CODE_OK);
  std::ostringstream f;
  f << "watch key received " << watched << " nav states in 1.5 s, plaintext " << plainGot << ", unknown key "
    << unknownGot << "; " << refused << " keys refused";
  report("security-clients", f.str());
}

// Well-formed marker samples, as the real marker would send them.
void publishImu(zmq::socket_t& pub, HeaderStamper& stamper, double seconds, int* sent) {
  const TimeNs until = clk().now() + secToNs(seconds);
  while (clk().now() < until) {
    v1::ImuSample sample;
    stamper.stamp(sample.mutable_header(), clk().now(), clk());
    sample.mutable_q_r_i()->set_w(1.0);
    sample.mutable_angular_rate_i();
    sample.mutable_gravity_i()->set_z(9.81);
    sample.set_sys_status(5);
    sample.set_operation_mode(8);
    sample.mutable_calibration()->set_gyroscope(3);
    sample.mutable_calibration()->set_accelerometer(3);
    std::string bytes;
    sample.SerializeToString(&bytes);
    pub.send(zmq::buffer(std::string("imu")), zmq::send_flags::sndmore);
    pub.send(zmq::buffer(bytes), zmq::send_flags::none);
    ++*sent;
    clk().sleepUntil(clk().now() + msToNs(10));
  }
}

TEST(SecurityHil, ARoguePublisherOnTheMarkersPortGetsNoSampleIntoPaonavd) {
  auto sys = LoopbackSystem::start(options("security-rogue"));
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;
  ASSERT_TRUE(waitForNav(s, 15, [](const v1::NavState& n) { return n.marker().connected(); })) << s.logs();
  s.marker().signal(SIGKILL);
  ASSERT_TRUE(s.marker().wait(std::chrono::milliseconds(3000)).has_value());
  auto before = waitForNav(s, 5, [](const v1::NavState& n) { return !n.marker().connected(); });
  ASSERT_TRUE(before.has_value()) << "the killed marker still counts as connected";
  const uint64_t messagesBefore = before->marker().messages();

  // The same device id and endpoint, first in plaintext, then with a CURVE
  // key of its own: both for longer than paonavd's 1 s reconnect.
  int sent = 0;
  std::string reasons[2];
  HeaderStamper stamper("marker-01", v1::DEVICE_ROLE_MARKER, newSessionId());
  for (int attempt = 0; attempt < 2; ++attempt) {
    zmq::socket_t pub(sharedContext(), zmq::socket_type::pub);
    pub.set(zmq::sockopt::linger, 0);
    if (attempt == 1) {
      auto rogueKey = generateCurveKeys();
      ASSERT_TRUE(rogueKey.ok());
      pub.set(zmq::sockopt::curve_server, 1);
      pub.set(zmq::sockopt::curve_secretkey, rogueKey->secretKey);
    }
    // The previous socket's port is released by libzmq's I/O thread after
    // the close returns: wait for it rather than race it.
    for (int tries = 0;; ++tries) {
      try {
        pub.bind(s.markerPublishEndpoint());
        break;
      } catch (const zmq::error_t& e) {
        if (e.num() != EADDRINUSE || tries >= 100) throw;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    publishImu(pub, stamper, 2.5, &sent);
    // Not silent: the link is down with the reason the socket monitor gave.
    const auto latest = s.nav();
    ASSERT_FALSE(latest.empty());
    const std::string& reason = latest.back().nav.reason();
    EXPECT_NE(reason.find("marker handshake failed"), std::string::npos) << reason << "\n" << s.logs();
    EXPECT_NE(reason.find(attempt == 0 ? "does not use CURVE" : "server key does not match the pinned key"),
              std::string::npos)
        << reason;
    reasons[attempt] = reason;
  }
  const auto nav = s.nav();
  ASSERT_FALSE(nav.empty());
  const v1::NavState& last = nav.back().nav;
  EXPECT_FALSE(last.marker().connected()) << s.logs();
  EXPECT_EQ(last.marker().messages(), messagesBefore) << sent << " rogue samples sent\n" << s.logs();
  EXPECT_FALSE(last.live());
  EXPECT_TRUE(s.daemon().running());
  // Both rogues are in the audit log, with the marker's socket and why.
  int audited = 0;
  std::istringstream audit(readFile(s.workDir() + "/state/audit/audit.jsonl").valueOr(""));
  for (std::string line; std::getline(audit, line);) {
    const auto e = nlohmann::json::parse(line, nullptr, false);
    if (e.is_object() && e.value("kind", "") == "handshake_failed" && e.value("socket", "") == "marker") ++audited;
  }
  EXPECT_GE(audited, 2) << "one per rogue at least\n" << s.logs();
  // The real marker, with its key, is taken back at once.
  ASSERT_TRUE(s.restartMarker().ok());
  EXPECT_TRUE(waitForNav(s, 10, [](const v1::NavState& n) { return n.marker().connected(); })) << s.logs();
  auto clean = waitForNav(s, 5, [](const v1::NavState& n) { return n.reason().find("handshake") == std::string::npos; });
  EXPECT_TRUE(clean.has_value()) << "the handshake problem outlived the real marker's return";
  std::ostringstream f;
  f << sent << " rogue marker samples (plaintext, then an unknown CURVE key): " << last.marker().messages() - messagesBefore
    << " reached paonavd; " << audited << " handshake_failed audit entries; reasons: \"" << reasons[0] << "\", \""
    << reasons[1] << "\"";
  report("security-rogue", f.str());
}

}  // namespace
}  // namespace paonav::hil
