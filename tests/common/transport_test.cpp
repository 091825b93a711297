#include <gtest/gtest.h>

#include <thread>

#include "paonav/common/transport.h"
#include "paonav/v1/imu.pb.h"

namespace paonav {
namespace {

// PUB/SUB is lossy until the subscription propagates: publish until received.
std::optional<Message> publishUntilReceived(Publisher& pub, Subscriber& sub, const std::string& topic,
                                            const std::string& payload) {
  for (int i = 0; i < 200; ++i) {
    EXPECT_TRUE(pub.publish(topic, payload).ok());
    auto m = sub.receive(10);
    EXPECT_TRUE(m.ok());
    if (m.ok() && *m) return **m;
  }
  return std::nullopt;
}

TEST(Transport, PubSubOnEphemeralPortCarriesTopicAndPayload) {
  auto pub = Publisher::bind("tcp://127.0.0.1:*");
  ASSERT_TRUE(pub.ok()) << pub.error().describe();
  EXPECT_NE(pub->endpoint().find("tcp://127.0.0.1:"), std::string::npos);
  auto sub = Subscriber::connect({pub->endpoint()}, {"imu"});
  ASSERT_TRUE(sub.ok());
  v1::ImuSample s;
  s.mutable_header()->set_sequence(17);
  std::string bytes;
  s.SerializeToString(&bytes);
  auto m = publishUntilReceived(*pub, *sub, "imu", bytes);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->topic, "imu");
  v1::ImuSample back;
  ASSERT_TRUE(back.ParseFromString(m->payload));
  EXPECT_EQ(back.header().sequence(), 17u);
}

TEST(Transport, SubscriberFiltersTopics) {
  auto pub = Publisher::bind("tcp://127.0.0.1:*");
  ASSERT_TRUE(pub.ok());
  auto sub = Subscriber::connect({pub->endpoint()}, {"health"});
  ASSERT_TRUE(sub.ok());
  ASSERT_TRUE(publishUntilReceived(*pub, *sub, "health", "h").has_value());
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(pub->publish("imu", "x").ok());
  ASSERT_TRUE(pub->publish("health", "last").ok());
  auto m = sub->receive(500);
  ASSERT_TRUE(m.ok() && *m);
  EXPECT_EQ((*m)->topic, "health");
}

TEST(Transport, MalformedMultipartIsCountedNotDelivered) {
  auto sub0 = Subscriber::connect({}, {});
  ASSERT_TRUE(sub0.ok());
  // A raw PUB that sends three frames.
  zmq::socket_t raw(sharedContext(), zmq::socket_type::pub);
  raw.bind("tcp://127.0.0.1:*");
  const std::string ep = raw.get(zmq::sockopt::last_endpoint);
  auto sub = Subscriber::connect({ep}, {});
  ASSERT_TRUE(sub.ok());
  bool sawError = false;
  for (int i = 0; i < 200 && !sawError; ++i) {
    raw.send(zmq::buffer(std::string("a")), zmq::send_flags::sndmore);
    raw.send(zmq::buffer(std::string("b")), zmq::send_flags::sndmore);
    raw.send(zmq::buffer(std::string("c")), zmq::send_flags::none);
    auto m = sub->receive(10);
    if (!m.ok()) {
      sawError = true;
      EXPECT_EQ(m.error().code, ErrorCode::kCorrupt);
    } else {
      EXPECT_FALSE(m->has_value());
    }
  }
  EXPECT_TRUE(sawError);
  EXPECT_GE(sub->malformed(), 1u);
}

TEST(Transport, ReqRepRoundTripAndTimeoutThenRecovery) {
  auto rep = Replier::bind("tcp://127.0.0.1:*");
  ASSERT_TRUE(rep.ok());
  auto req = Requester::connect(rep->endpoint());
  ASSERT_TRUE(req.ok());
  // Nobody answers: a timeout, not a hang.
  auto t = req->request("first", 100);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().code, ErrorCode::kTimeout);
  // Drain the unanswered request so the next one is the live one.
  auto r0 = rep->receive(500);
  ASSERT_TRUE(r0.ok() && *r0);
  ASSERT_TRUE(rep->reply("late").ok());
  std::thread server([&] {
    auto r = rep->receive(2000);
    ASSERT_TRUE(r.ok() && *r);
    ASSERT_TRUE(rep->reply("echo:" + **r).ok());
  });
  auto reply = req->request("second", 2000);
  server.join();
  ASSERT_TRUE(reply.ok()) << reply.error().describe();
  EXPECT_EQ(*reply, "echo:second");  // the late reply to "first" was discarded (REQ_CORRELATE)
}

TEST(Transport, BindingABusyPortIsUnavailable) {
  auto a = Publisher::bind("tcp://127.0.0.1:*");
  ASSERT_TRUE(a.ok());
  auto b = Publisher::bind(a->endpoint());
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().code, ErrorCode::kUnavailable);
}

TEST(Transport, BadEndpointIsInvalidArgument) {
  auto a = Publisher::bind("nonsense://x");
  ASSERT_FALSE(a.ok());
}

}  // namespace
}  // namespace paonav

namespace paonav {
namespace {

// libzmq never reconnects after a peer exceeded maxMessageBytes; reconnect()
// is how a silent link heals.
TEST(Transport, ReconnectHealsALinkKilledByAnOversizedMessage) {
  auto pub = Publisher::bind("tcp://127.0.0.1:*");
  ASSERT_TRUE(pub.ok());
  SocketOptions small;
  small.maxMessageBytes = 1024;
  auto sub = Subscriber::connect({pub->endpoint()}, {"imu"}, small);
  ASSERT_TRUE(sub.ok());
  ASSERT_TRUE(publishUntilReceived(*pub, *sub, "imu", "hello").has_value());
  ASSERT_TRUE(pub->publish("imu", std::string(4096, 'x')).ok());
  bool dead = true;
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(pub->publish("imu", "after").ok());
    auto m = sub->receive(10);
    if (m.ok() && *m && (*m)->payload == "after") dead = false;
  }
  EXPECT_TRUE(dead) << "libzmq reconnected by itself; reconnect() may no longer be needed";
  ASSERT_TRUE(sub->reconnect().ok());
  EXPECT_TRUE(publishUntilReceived(*pub, *sub, "imu", "healed").has_value());
  EXPECT_EQ(sub->reconnects(), 1u);
}

}  // namespace
}  // namespace paonav
