// The socket monitor on a CURVE client pinned to a server key: what a rogue
// server on the pinned endpoint looks like from the client's side, where no
// ZAP handler is asked and no message ever arrives.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "paonav/common/socket_monitor.h"
#include "paonav/common/transport.h"

namespace paonav {
namespace {

// A raw server socket on an ephemeral port: CURVE with `secretKey`, or plaintext.
struct Server {
  zmq::socket_t socket{sharedContext(), zmq::socket_type::pub};
  std::string endpoint;
  explicit Server(const std::string& secretKey) {
    socket.set(zmq::sockopt::linger, 0);
    if (!secretKey.empty()) {
      socket.set(zmq::sockopt::curve_server, 1);
      socket.set(zmq::sockopt::curve_secretkey, secretKey);
    }
    socket.bind("tcp://127.0.0.1:*");
    endpoint = socket.get(zmq::sockopt::last_endpoint);
  }
};

// Drains the monitor for up to `seconds` until an event of `kind` arrives.
std::vector<SocketEvent> eventsUntil(SocketMonitor& m, SocketEvent::Kind kind, double seconds) {
  std::vector<SocketEvent> all;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    for (auto& e : m.drain()) all.push_back(e);
    for (const auto& e : all)
      if (e.kind == kind) return all;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return all;
}

bool anyFailure(const std::vector<SocketEvent>& events) {
  for (const auto& e : events)
    if (e.handshakeFailure()) return true;
  return false;
}

SocketOptions pinnedTo(const std::string& serverPublic) {
  SocketOptions o;
  o.curve = generateCurveKeys().value();
  o.curve->serverKey = serverPublic;
  return o;
}

class SocketMonitorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!curveSupported()) GTEST_SKIP() << "libzmq without CURVE";
    device_ = generateCurveKeys().value();
  }
  CurveKeys device_;
};

TEST_F(SocketMonitorTest, TheRightServerKeyCompletesTheHandshake) {
  Server server(device_.secretKey);
  auto sub = Subscriber::connect({server.endpoint}, {"imu"}, pinnedTo(device_.publicKey));
  ASSERT_TRUE(sub.ok());
  auto monitor = SocketMonitor::attach(sub->socket());
  ASSERT_TRUE(monitor.ok()) << monitor.error().describe();
  ASSERT_TRUE(sub->reconnect().ok());  // what happened before attach() is not seen
  const auto events = eventsUntil(*monitor, SocketEvent::Kind::kHandshakeSucceeded, 3.0);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().kind, SocketEvent::Kind::kHandshakeSucceeded);
  EXPECT_FALSE(anyFailure(events));
}

TEST_F(SocketMonitorTest, ARogueServerWithAnotherKeyIsAFailedHandshakeNamedAsSuch) {
  const CurveKeys rogue = generateCurveKeys().value();
  Server server(rogue.secretKey);
  auto sub = Subscriber::connect({server.endpoint}, {"imu"}, pinnedTo(device_.publicKey));
  ASSERT_TRUE(sub.ok());
  auto monitor = SocketMonitor::attach(sub->socket());
  ASSERT_TRUE(monitor.ok());
  ASSERT_TRUE(sub->reconnect().ok());
  std::vector<SocketEvent> events;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (!anyFailure(events) && std::chrono::steady_clock::now() < end) {
    for (auto& e : monitor->drain()) events.push_back(e);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(anyFailure(events)) << events.size() << " events, none a failed handshake";
  for (const auto& e : events) {
    EXPECT_NE(e.kind, SocketEvent::Kind::kHandshakeSucceeded);
    if (!e.handshakeFailure()) continue;
    EXPECT_NE(e.describe(true).find("server key does not match the pinned key"), std::string::npos) << e.describe(true);
    EXPECT_NE(e.describe(true).find(server.endpoint.substr(6)), std::string::npos) << "names the peer";
  }
  // Nothing is delivered, however long the rogue publishes.
  int got = 0;
  for (int i = 0; i < 30; ++i) {
    server.socket.send(zmq::buffer(std::string("imu")), zmq::send_flags::sndmore);
    server.socket.send(zmq::buffer(std::string("payload")), zmq::send_flags::none);
    auto m = sub->receive(10);
    got += m.ok() && *m;
  }
  EXPECT_EQ(got, 0);
}

TEST_F(SocketMonitorTest, APlaintextServerIsAMechanismMismatch) {
  Server server("");
  auto sub = Subscriber::connect({server.endpoint}, {"imu"}, pinnedTo(device_.publicKey));
  ASSERT_TRUE(sub.ok());
  auto monitor = SocketMonitor::attach(sub->socket());
  ASSERT_TRUE(monitor.ok());
  ASSERT_TRUE(sub->reconnect().ok());
  const auto events = eventsUntil(*monitor, SocketEvent::Kind::kProtocolError, 3.0);
  std::string seen;
  for (const auto& e : events) seen += std::string(e.kindName()) + " " + std::to_string(e.value) + "; ";
  ASSERT_TRUE(anyFailure(events)) << seen;
  bool named = false;
  for (const auto& e : events)
    if (e.kind == SocketEvent::Kind::kProtocolError) named = e.describe(true).find("does not use CURVE") != std::string::npos;
  EXPECT_TRUE(named);
}

TEST_F(SocketMonitorTest, AClientPinnedToAnotherKeyIsSeenByTheServer) {
  // The server side of the same failure: paonavd's nav port and a client
  // that has an outdated paonavd.pub.
  SocketOptions serverOptions;
  serverOptions.curve = device_;
  auto pub = Publisher::bind("tcp://127.0.0.1:*", serverOptions);
  ASSERT_TRUE(pub.ok()) << pub.error().describe();
  auto monitor = SocketMonitor::attach(pub->socket());
  ASSERT_TRUE(monitor.ok());
  auto sub = Subscriber::connect({pub->endpoint()}, {"nav"}, pinnedTo(generateCurveKeys()->publicKey));
  ASSERT_TRUE(sub.ok());
  std::vector<SocketEvent> events;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (!anyFailure(events) && std::chrono::steady_clock::now() < end) {
    for (auto& e : monitor->drain()) events.push_back(e);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(anyFailure(events));
  for (const auto& e : events) {
    if (e.handshakeFailure()) {
      EXPECT_NE(e.describe(false).find("client"), std::string::npos) << e.describe(false);
    }
  }
}

}  // namespace
}  // namespace paonav
