// paonavd's OpenIGTLink server, checked with OpenIGTLink's own client classes:
// the transforms equal the nav state, STATUS says when it is not live, and a
// client that stalls or leaves does not disturb the others.
#include <gtest/gtest.h>

#include <igtlStatusMessage.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <map>
#include <thread>

#include "paonav/common/config.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/igtl_server.h"
#include "igtl_client.h"

namespace paonav::daemon {
namespace {

using test::IgtlClient;
using test::Received;

IgtlConfig testConfig() {
  IgtlConfig c;
  c.enabled = true;
  c.port = 0;
  c.rateHz = 200.0;
  c.statusPeriodS = 0.2;
  return c;
}

v1::NavState trackingNav(const Quat& fragment, v1::NavMode mode = v1::NAV_MODE_TRACKING_OPTICAL, bool live = true) {
  v1::NavState nav;
  nav.set_mode(mode);
  nav.set_live(live);
  auto* q = nav.mutable_fragment_rotation_p();
  q->set_w(fragment.w());
  q->set_x(fragment.x());
  q->set_y(fragment.y());
  q->set_z(fragment.z());
  return nav;
}

void expectMatrix(const igtl::Matrix4x4& m, const Quat& q, const Vec3& tMm) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(m[i][j], r(i, j), 1e-6) << i << "," << j;
    EXPECT_NEAR(m[i][3], tMm[i], 1e-3) << "translation " << i;
  }
  EXPECT_FLOAT_EQ(m[3][3], 1.0f);
}

// Offers the same nav state until the client has read a message of `device`.
std::optional<Received> offerUntil(IgtlServer& server, IgtlClient& client, const v1::NavState& nav, TimeNs now,
                                   const std::string& device) {
  std::atomic<bool> done{false};
  std::thread feeder([&] {
    while (!done) {
      server.offer(nav, now);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  auto r = client.until(device);
  done = true;
  feeder.join();
  return r;
}

TEST(IgtlServer, SendsTheFragmentInAppAndTheMarkerInCameraAsTheNavStateSays) {
  auto server = IgtlServer::start(testConfig());
  ASSERT_TRUE(server.ok()) << server.error().message;
  IgtlClient client((*server)->port());
  ASSERT_TRUE(client.connected());
  const Quat fragment = Quat(Eigen::AngleAxisd(0.3, Vec3(0.2, -0.5, 0.8).normalized())).normalized();
  const Pose marker{Quat(Eigen::AngleAxisd(2.5, Vec3(1, 0.3, -0.2).normalized())).normalized(), Vec3(0.021, -0.034, 0.412)};
  const TimeNs now = 10 * kNsPerSec;
  (*server)->offerMarkerPose(now - 20 * kNsPerMs, marker);
  const auto f = offerUntil(**server, client, trackingNav(fragment), now, "FragmentToAPP");
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->type, "TRANSFORM");
  expectMatrix(f->matrix, fragment, Vec3::Zero());
  const auto m = offerUntil(**server, client, trackingNav(fragment), now, "MarkerToCamera");
  ASSERT_TRUE(m.has_value());
  expectMatrix(m->matrix, marker.q, marker.t * 1000.0);  // mm
  const auto s = client.until("paonav");
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->type, "STATUS");
  EXPECT_EQ(s->code, igtl::StatusMessage::STATUS_OK);
  EXPECT_EQ(s->errorName, "TRACKING_OPTICAL");
}

TEST(IgtlServer, SaysStaleAndStopsTheTransformsWhenTheNavStateIsNotLive) {
  auto server = IgtlServer::start(testConfig());
  ASSERT_TRUE(server.ok()) << server.error().message;
  IgtlClient client((*server)->port());
  ASSERT_TRUE(client.connected());
  const TimeNs now = 10 * kNsPerSec;
  (*server)->offerMarkerPose(now, Pose{});
  v1::NavState stale = trackingNav(Quat::Identity(), v1::NAV_MODE_STALE, false);
  stale.set_reason("no frame from the tracker for 312 ms");
  // The first STATUS may predate the first offer (NO_NAV_YET): wait for STALE.
  std::optional<Received> s;
  for (int i = 0; i < 50 && !(s && s->errorName == "STALE"); ++i) s = offerUntil(**server, client, stale, now, "paonav");
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->code, igtl::StatusMessage::STATUS_TIME_OUT);
  EXPECT_EQ(s->errorName, "STALE");
  EXPECT_EQ(s->text, "no frame from the tracker for 312 ms");
  EXPECT_EQ(s->subCode, v1::NAV_MODE_STALE);
  // While stale, only STATUS arrives: several periods of it and no transform.
  std::atomic<bool> done{false};
  std::thread feeder([&] {
    while (!done) {
      (*server)->offer(stale, now);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  for (int i = 0; i < 3; ++i) {
    const auto r = client.next();
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->type, "STATUS") << r->device;
  }
  done = true;
  feeder.join();
  // Tracking lost by the IMU-only path but still live: transforms again.
  const auto f = offerUntil(**server, client, trackingNav(Quat::Identity(), v1::NAV_MODE_TRACKING_IMU_ONLY), now,
                            "FragmentToAPP");
  ASSERT_TRUE(f.has_value());
}

TEST(IgtlServer, SaysStaleOnItsOwnWhenNoNavStateArrives) {
  auto server = IgtlServer::start(testConfig());
  ASSERT_TRUE(server.ok());
  IgtlClient client((*server)->port());
  ASSERT_TRUE(client.connected());
  (*server)->offer(trackingNav(Quat::Identity()), 0);  // then paonavd's loop goes silent
  for (int i = 0; i < 200; ++i) {
    const auto r = client.until("paonav");
    ASSERT_TRUE(r.has_value());
    if (r->errorName == "STALE") {
      EXPECT_NE(r->text.find("no nav state from paonavd"), std::string::npos) << r->text;
      return;
    }
  }
  FAIL() << "no STALE status after the nav state stopped";
}

TEST(IgtlServer, AStalledClientIsDroppedAndAClosedOneLeavesTheOthersServed) {
  IgtlConfig c = testConfig();
  c.queueMessages = 8;
  c.stallTimeoutS = 0.3;
  c.rateHz = 1000.0;
  auto server = IgtlServer::start(c);
  ASSERT_TRUE(server.ok());
  // Never reads, with a tiny receive window so the server's writes back up soon.
  const int stalled = ::socket(AF_INET, SOCK_STREAM, 0);
  const int small = 2048;
  ::setsockopt(stalled, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>((*server)->port()));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(stalled, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  auto leaving = std::make_unique<IgtlClient>((*server)->port());
  IgtlClient reader((*server)->port());
  ASSERT_TRUE(leaving->connected() && reader.connected());
  leaving.reset();  // closes at once
  // A fat stream so the stalled client's socket buffers fill: offer until the
  // server has dropped it, reading with the healthy client all along.
  std::atomic<bool> done{false};
  std::thread feeder([&] {
    Quat q = Quat::Identity();
    while (!done) {
      q = (q * Quat(Eigen::AngleAxisd(0.01, Vec3::UnitZ()))).normalized();
      (*server)->offer(trackingNav(q), 0);
      (*server)->offerMarkerPose(0, Pose{q, Vec3(0.01, 0.02, 0.3)});
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  bool stalledDropped = false;
  for (int i = 0; i < 200000 && !stalledDropped; ++i) {
    ASSERT_TRUE(reader.next().has_value()) << "the reading client starved";
    stalledDropped = (*server)->counters().clientsDropped >= 1 && (*server)->counters().clients == 1;
  }
  done = true;
  feeder.join();
  EXPECT_TRUE(stalledDropped);
  const IgtlCounters n = (*server)->counters();
  EXPECT_EQ(n.clientsAccepted, 3u);
  EXPECT_GT(n.messagesDropped, 0u) << "the stalled client's queue overflowed";
  // The healthy client is still served.
  const Quat q(Eigen::AngleAxisd(0.7, Vec3::UnitX()));
  const auto f = offerUntil(**server, reader, trackingNav(q.normalized()), 0, "FragmentToAPP");
  ASSERT_TRUE(f.has_value());
  ::close(stalled);
}

TEST(IgtlConfig, ReadsTheIgtlSectionAndRefusesBadDeviceNames) {
  auto doc = parseToml("[igtl]\nenabled = true\nport = 18945\nrate_hz = 60\nbind = \"0.0.0.0\"\n"
                       "fragment_device = \"Frag\"\nmax_clients = 3\n",
                       "test.toml");
  ASSERT_TRUE(doc.ok());
  auto c = readDaemonConfig(*doc);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_TRUE(c->igtl.enabled);
  EXPECT_EQ(c->igtl.port, 18945);
  EXPECT_EQ(c->igtl.rateHz, 60.0);
  EXPECT_EQ(c->igtl.bind, "0.0.0.0");
  EXPECT_EQ(c->igtl.fragmentDevice, "Frag");
  EXPECT_EQ(c->igtl.markerDevice, "MarkerToCamera");
  EXPECT_EQ(c->igtl.maxClients, 3);
  auto defaults = readDaemonConfig(*parseToml("", "empty.toml"));
  ASSERT_TRUE(defaults.ok());
  EXPECT_FALSE(defaults->igtl.enabled) << "off unless configured";
  EXPECT_EQ(defaults->igtl.port, 18944);
  EXPECT_EQ(defaults->igtl.bind, "127.0.0.1");
  auto longName = readDaemonConfig(*parseToml("[igtl]\nmarker_device = \"ThisNameIsLongerThan20\"\n", "t.toml"));
  ASSERT_FALSE(longName.ok());
  EXPECT_NE(longName.error().message.find("igtl.marker_device"), std::string::npos);
  EXPECT_FALSE(readDaemonConfig(*parseToml("[igtl]\nport = 70000\n", "t.toml")).ok());
  EXPECT_FALSE(readDaemonConfig(*parseToml("[igtl]\nrate = 5\n", "t.toml")).ok()) << "unknown key";
}

TEST(IgtlServer, RefusesABindAddressItCannotUse) {
  IgtlConfig c = testConfig();
  c.bind = "not-an-address.invalid";
  EXPECT_FALSE(IgtlServer::start(c).ok());
}

}  // namespace
}  // namespace paonav::daemon
