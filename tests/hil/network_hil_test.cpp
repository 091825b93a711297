// hil 4: a paused publisher (SIGSTOP/SIGCONT) and a burst of corrupted
// messages on the device ports; the daemon stays up and recovers.
#include <gtest/gtest.h>

#include <csignal>
#include <random>
#include <sstream>
#include <zmq.hpp>

#include "hil_checks.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/imu.pb.h"

namespace paonav::hil {
namespace {

const std::string kScenario = [] {
  ShortWorkflow w;
  w.name = "hil-network";
  w.seed = 17;
  return scenarioToml(w);
}();

const MonotonicClock& clk() { return MonotonicClock::instance(); }

double resumedAfterMs(const LoopbackSystem& s, TimeNs since) {
  for (const NavSample& n : s.navBetween(since, clk().now()))
    if (trackingLive(n.nav)) return nsToMs(n.received - since);
  return -1;
}

// Garbage of every kind a broken or hostile peer could send on a device port.
// The oversized message comes once, last: over the IMU subscriber's limit
// libzmq drops the connection (paonavd heals it after 1 s of silence), so
// one in every six made it drop before the rest of the garbage could reach
// the parser, and whether any was counted became a race.
void sendGarbage(zmq::socket_t& pub, const std::string& topic, std::mt19937& rng, int count) {
  std::uniform_int_distribution<int> byte(0, 255), len(0, 3000);
  for (int i = 0; i < count; ++i) {
    std::string junk(static_cast<size_t>(len(rng)), '\0');
    for (char& c : junk) c = static_cast<char>(byte(rng));
    switch (i == count - 1 ? 4 : i % 6 == 4 ? 5 : i % 6) {
      case 0:  // random bytes under the right topic
        pub.send(zmq::buffer(topic), zmq::send_flags::sndmore);
        pub.send(zmq::buffer(junk), zmq::send_flags::none);
        break;
      case 1:  // a single frame
        pub.send(zmq::buffer(topic + junk), zmq::send_flags::none);
        break;
      case 2:  // three frames
        pub.send(zmq::buffer(topic), zmq::send_flags::sndmore);
        pub.send(zmq::buffer(junk), zmq::send_flags::sndmore);
        pub.send(zmq::buffer(junk), zmq::send_flags::none);
        break;
      case 3: {  // a well-formed message with insane content
        std::string bytes;
        if (topic == "imu") {
          v1::ImuSample s;
          s.mutable_header()->set_capture_time_ns(-5);
          s.mutable_q_r_i()->set_w(std::nan(""));
          s.SerializeToString(&bytes);
        } else {
          v1::CameraFrame f;
          f.set_width(1280);
          f.set_height(720);
          f.set_stride(100);  // smaller than the width
          f.set_encoding(v1::PIXEL_ENCODING_GRAY8);
          f.set_data(junk);
          f.SerializeToString(&bytes);
        }
        pub.send(zmq::buffer(topic), zmq::send_flags::sndmore);
        pub.send(zmq::buffer(bytes), zmq::send_flags::none);
        break;
      }
      case 4: {  // oversized
        const std::string big(9u << 20, 'x');
        pub.send(zmq::buffer(topic), zmq::send_flags::sndmore);
        pub.send(zmq::buffer(big), zmq::send_flags::none);
        break;
      }
      default: {  // a non-unit quaternion / a JPEG that is not one
        std::string bytes;
        if (topic == "imu") {
          v1::ImuSample s;
          s.mutable_q_r_i()->set_w(3.0);
          s.SerializeToString(&bytes);
        } else {
          v1::CameraFrame f;
          f.set_width(1280);
          f.set_height(720);
          f.set_stride(1280);
          f.set_encoding(v1::PIXEL_ENCODING_JPEG);
          f.set_data(junk);
          f.SerializeToString(&bytes);
        }
        pub.send(zmq::buffer(topic), zmq::send_flags::sndmore);
        pub.send(zmq::buffer(bytes), zmq::send_flags::none);
      }
    }
  }
}

TEST(HilNetwork, PausedPublishersAndCorruptedBurstsAreSurvived) {
  auto sys = LoopbackSystem::startTracking("network", kScenario);
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;

  // Pause each device's publisher for 1.5 s.
  std::ostringstream f;
  for (auto* dev : {&s.tracker(), &s.marker()}) {
    s.sleepUntilScenario(nsToSec(s.scenarioNow()) + 1.0);
    const TimeNs paused = clk().now();
    dev->signal(SIGSTOP);
    clk().sleepUntil(paused + secToNs(1.5));
    dev->signal(SIGCONT);
    const TimeNs resumed = clk().now();
    clk().sleepUntil(resumed + secToNs(2.5));
    int stale = 0, staleLive = 0;
    for (const NavSample& n : s.navBetween(paused, resumed)) {
      stale += n.nav.mode() == v1::NAV_MODE_STALE;
      staleLive += n.nav.mode() == v1::NAV_MODE_STALE && n.nav.live();
    }
    const double back = resumedAfterMs(s, resumed);
    f << (dev == &s.tracker() ? "tracker" : "marker") << " paused 1.5 s: " << stale << " STALE states, back after "
      << back << " ms; ";
    EXPECT_GT(stale, 0) << "a paused device must make the output STALE";
    EXPECT_EQ(staleLive, 0);
    EXPECT_GE(back, 0) << s.logs();
    EXPECT_LE(back, 2000);
    EXPECT_TRUE(s.daemon().running()) << s.logs();
  }

  // A corrupted burst on each device port, from an impostor on the same endpoint.
  std::mt19937 rng(5);
  for (int which = 0; which < 2; ++which) {
    auto& dev = which == 0 ? s.tracker() : s.marker();
    const std::string endpoint = which == 0 ? s.trackerPublishEndpoint() : s.markerPublishEndpoint();
    const std::string topic = which == 0 ? "frame" : "imu";
    dev.signal(SIGKILL);
    dev.wait(std::chrono::milliseconds(2000));
    {
      zmq::socket_t pub(sharedContext(), zmq::socket_type::pub);
      pub.set(zmq::sockopt::linger, 0);
      // With the device's own key: an unauthenticated impostor gets nothing in
      // at all (security_hil_test); this one tests parsing behind the crypto.
      ASSERT_TRUE(s.secureAsDevice(pub, which == 0).ok());
      pub.bind(endpoint);
      const TimeNs until = clk().now() + secToNs(1.5);
      while (clk().now() < until) {
        sendGarbage(pub, topic, rng, 60);
        clk().sleepUntil(clk().now() + msToNs(20));
      }
    }
    EXPECT_TRUE(s.daemon().running()) << "paonavd died on corrupted " << topic << " messages\n" << s.logs();
    const TimeNs restarted = clk().now();
    ASSERT_TRUE((which == 0 ? s.restartTracker() : s.restartMarker()).ok());
    clk().sleepUntil(restarted + secToNs(3.0));
    const double back = resumedAfterMs(s, restarted);
    const auto latest = s.nav();
    ASSERT_FALSE(latest.empty());
    const auto& link = which == 0 ? latest.back().nav.tracker() : latest.back().nav.marker();
    f << topic << " burst: " << link.rejected() << " messages rejected, tracking back " << back
      << " ms after the device restarted; ";
    EXPECT_GT(link.rejected(), 0u) << "the garbage must be counted";
    EXPECT_GE(back, 0) << s.logs();
    EXPECT_LE(back, 2000);
  }
  report("network", f.str());
  EXPECT_TRUE(s.daemon().running());
}

}  // namespace
}  // namespace paonav::hil
