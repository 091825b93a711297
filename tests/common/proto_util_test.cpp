#include <gtest/gtest.h>

#include "paonav/common/proto_util.h"
#include "paonav/v1/imu.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav {
namespace {

TEST(ProtoUtil, QuaternionRoundTripAndValidation) {
  const Quat q = expQuat(Vec3(0.1, 0.2, -0.3));
  v1::Quaternion p;
  toProto(q, &p);
  auto back = fromProto(p);
  ASSERT_TRUE(back.ok());
  EXPECT_LT(angleBetween(*back, q), 1e-12);
  p.set_w(0.0);
  EXPECT_FALSE(fromProto(p).ok());
}

TEST(ProtoUtil, HeaderStamperCountsAndStamps) {
  ManualClock clock(1000);
  HeaderStamper s("marker-1", v1::DEVICE_ROLE_MARKER, 42);
  v1::Header h;
  s.stamp(&h, 900, clock);
  EXPECT_EQ(h.sequence(), 0u);
  s.stamp(&h, 950, clock);
  EXPECT_EQ(h.sequence(), 1u);
  EXPECT_EQ(h.capture_time_ns(), 950);
  EXPECT_EQ(h.publish_time_ns(), 1000);
  EXPECT_EQ(h.session_id(), 42u);
  EXPECT_EQ(h.device_id(), "marker-1");
}

// Golden bytes: a change that alters the encoding of an existing field (a
// renumbered tag, a changed type) breaks this test (DESIGN §4).
TEST(ProtoUtil, GoldenImuSampleEncoding) {
  v1::ImuSample s;
  s.mutable_header()->set_device_id("m");
  s.mutable_header()->set_sequence(3);
  s.mutable_q_r_i()->set_w(1.0);
  s.set_sys_status(5);
  std::string bytes;
  ASSERT_TRUE(s.SerializeToString(&bytes));
  const std::string golden("\x0a\x05\x0a\x01m\x18\x03\x12\x09\x09\x00\x00\x00\x00\x00\x00\xf0\x3f\x30\x05", 20);
  EXPECT_EQ(bytes, golden);
}

TEST(ProtoUtil, ParseRejectsOversizedAndGarbage) {
  v1::NavState n;
  EXPECT_FALSE(parseMessage(std::string(100, 'x'), &n, 10).ok());
  EXPECT_FALSE(parseMessage("\xff\xff\xff", &n, 100).ok());
}

TEST(ProtoUtil, JsonRoundTrip) {
  v1::NavState n;
  n.set_mode(v1::NAV_MODE_TRACKING_OPTICAL);
  n.mutable_current()->mutable_radiographic()->set_inclination_deg(41.5);
  auto j = toJson(n);
  ASSERT_TRUE(j.ok());
  EXPECT_NE(j->find("\"inclination_deg\": 41.5"), std::string::npos) << *j;
  v1::NavState back;
  ASSERT_TRUE(fromJson(*j, &back).ok());
  EXPECT_EQ(back.current().radiographic().inclination_deg(), 41.5);
  EXPECT_FALSE(fromJson("{\"nope\": 1}", &back).ok());
}

}  // namespace
}  // namespace paonav
