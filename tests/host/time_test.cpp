// Time alignment: the IMU ring with slerp and the probe/echo clock offset.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "paonav/host/time/clock_offset.h"
#include "paonav/host/time/imu_buffer.h"

namespace paonav::host {
namespace {

ImuMeasurement sample(TimeNs t, const Quat& q, const Vec3& w = Vec3::Zero()) {
  ImuMeasurement m;
  m.t = t;
  m.qRI = q;
  m.angularRateI = w;
  m.calibSys = m.calibGyro = m.calibAccel = 3;
  return m;
}

// A constant rotation about a fixed axis: exact R_R_I(t) for checking slerp.
Quat rotating(TimeNs t) { return expQuat(Vec3(0.3, -0.2, 0.9).normalized() * (0.5 * nsToSec(t))); }

TEST(ImuBuffer, SlerpsBetweenSamplesAtTheFrameTime) {
  ImuBuffer buf;
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(buf.push(sample(i * 10 * kNsPerMs, rotating(i * 10 * kNsPerMs))).ok());
  for (TimeNs t : {TimeNs{3'300'000}, TimeNs{505'000'000}, TimeNs{987'654'321}}) {
    auto q = buf.at(t);
    ASSERT_TRUE(q.has_value());
    EXPECT_LT(rad2deg(angleBetween(*q, rotating(t))), 1e-6);
  }
  EXPECT_FALSE(buf.at(-1).has_value());
  EXPECT_EQ(buf.counters().accepted, 100u);
}

TEST(ImuBuffer, ExtrapolatesALittleWithTheRateThenStops) {
  ImuBuffer buf;
  const Vec3 w = Vec3(0.3, -0.2, 0.9).normalized() * 0.5;  // rad/s, body = fixed axis
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(buf.push(sample(i * 10 * kNsPerMs, rotating(i * 10 * kNsPerMs), w)).ok());
  const TimeNs t = 90 * kNsPerMs + 20 * kNsPerMs;
  auto q = buf.at(t);
  ASSERT_TRUE(q.has_value());
  EXPECT_LT(rad2deg(angleBetween(*q, rotating(t))), 1e-6);
  EXPECT_FALSE(buf.at(90 * kNsPerMs + 50 * kNsPerMs).has_value());
}

TEST(ImuBuffer, DoesNotInterpolateAcrossAHole) {
  ImuBuffer buf;
  ASSERT_TRUE(buf.push(sample(0, Quat::Identity())).ok());
  ASSERT_TRUE(buf.push(sample(500 * kNsPerMs, Quat::Identity())).ok());
  EXPECT_FALSE(buf.at(250 * kNsPerMs).has_value());
}

TEST(ImuBuffer, RejectsAndCountsDuplicatesOutOfOrderAndBadQuaternionsLeavingItUnchanged) {
  ImuBuffer buf;
  ASSERT_TRUE(buf.push(sample(0, Quat::Identity())).ok());
  ASSERT_TRUE(buf.push(sample(10 * kNsPerMs, rotating(10 * kNsPerMs))).ok());
  const Quat before = *buf.at(5 * kNsPerMs);

  auto dup = buf.push(sample(10 * kNsPerMs, Quat(rotX(1.0))));
  EXPECT_EQ(dup.error().code, ErrorCode::kOutOfRange);
  auto past = buf.push(sample(5 * kNsPerMs, Quat(rotX(1.0))));
  EXPECT_EQ(past.error().code, ErrorCode::kOutOfRange);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(buf.push(sample(20 * kNsPerMs, Quat(nan, 0, 0, 0))).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(buf.push(sample(20 * kNsPerMs, Quat(0.8, 0, 0, 0))).error().code, ErrorCode::kInvalidArgument);
  ImuMeasurement badCal = sample(20 * kNsPerMs, Quat::Identity());
  badCal.calibGyro = 7;
  EXPECT_FALSE(buf.push(badCal).ok());

  EXPECT_EQ(buf.counters().duplicate, 1u);
  EXPECT_EQ(buf.counters().outOfOrder, 1u);
  EXPECT_EQ(buf.counters().invalid, 3u);
  EXPECT_EQ(buf.size(), 2u);
  EXPECT_EQ(buf.newest()->t, 10 * kNsPerMs);
  EXPECT_LT(angleBetween(*buf.at(5 * kNsPerMs), before), 1e-12);
}

TEST(ImuBuffer, MotionIsTheLargestRotationInTheWindow) {
  ImuBuffer buf;
  for (int i = 0; i <= 200; ++i) {
    const double deg = i < 100 ? 0.0 : 0.02 * (i - 100);  // 2 deg over the second second
    ASSERT_TRUE(buf.push(sample(i * 10 * kNsPerMs, expQuat(Vec3::UnitX() * deg2rad(deg)))).ok());
  }
  EXPECT_NEAR(*buf.motionDeg(kNsPerSec, 1.0), 0.0, 1e-9);
  EXPECT_NEAR(*buf.motionDeg(2 * kNsPerSec, 1.0), 2.0, 1e-6);
  EXPECT_NEAR(*buf.motionDeg(2 * kNsPerSec, 0.5), 1.0, 1e-6);
  EXPECT_FALSE(buf.motionDeg(-5 * kNsPerSec, 1.0).has_value());
}

TEST(ImuBuffer, KeepsOnlyItsCapacity) {
  ImuBuffer buf(ImuBufferOptions{.capacity = 50});
  for (int i = 0; i < 120; ++i) ASSERT_TRUE(buf.push(sample(i * kNsPerMs, Quat::Identity())).ok());
  EXPECT_EQ(buf.size(), 50u);
  EXPECT_EQ(buf.oldest()->t, 70 * kNsPerMs);
}

TEST(ClockOffset, MinimumRttProbeBoundsTheErrorByHalfItsRoundTrip) {
  const TimeNs trueOffset = 123'456'789'000;  // device = host + offset
  std::mt19937 rng(5);
  std::exponential_distribution<double> queue(1.0 / 3e6);  // mean 3 ms, one-sided
  ClockOffsetEstimator est;
  TimeNs host = 10 * kNsPerSec;
  for (int i = 0; i < 40; ++i) {
    const TimeNs up = 200'000 + static_cast<TimeNs>(queue(rng));
    const TimeNs down = 200'000 + static_cast<TimeNs>(queue(rng));
    ClockProbe p{host, host + up + trueOffset, host + up + down};
    ASSERT_TRUE(est.addProbe(42, p).ok());
    host += 100 * kNsPerMs;
  }
  auto e = est.estimate();
  ASSERT_TRUE(e.has_value());
  EXPECT_LE(std::abs(e->offsetNs - trueOffset), e->uncertaintyNs);
  EXPECT_LT(e->uncertaintyNs, 2 * kNsPerMs);
  EXPECT_EQ(e->probes, 32u);
  EXPECT_NEAR(static_cast<double>(*est.toHost(5 * kNsPerSec + trueOffset)), 5e9, static_cast<double>(e->uncertaintyNs));
  EXPECT_EQ(*est.toDevice(*est.toHost(777)), 777);
}

TEST(ClockOffset, ANewSessionResetsAndBadProbesChangeNothing) {
  ClockOffsetEstimator est;
  EXPECT_EQ(est.toHost(0).error().code, ErrorCode::kPrecondition);
  ASSERT_TRUE(est.addProbe(1, {0, 1000 + 500, 1000}).ok());
  const auto before = *est.estimate();
  EXPECT_EQ(est.addProbe(1, {1000, 5, 900}).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(est.addProbe(1, {0, 5, 2 * kNsPerSec}).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(est.estimate()->offsetNs, before.offsetNs);
  EXPECT_EQ(est.estimate()->probes, 1u);
  // The device restarted: its clock is another one.
  ASSERT_TRUE(est.addProbe(2, {2000, 2000 + 700 + 9'000'000, 2000 + 1400}).ok());
  EXPECT_EQ(est.estimate()->probes, 1u);
  EXPECT_EQ(est.estimate()->offsetNs, 9'000'000);
  EXPECT_EQ(est.resets(), 1u);
}

// A probe sent at host time `host` to a device whose clock is host + offset,
// over a symmetric path of one-way delay `delay`.
ClockProbe honestProbe(TimeNs host, TimeNs offset, TimeNs delay) {
  return {host, host + delay + offset, host + 2 * delay};
}

TEST(ClockOffset, OneBadEchoIsNeverTheEstimateHoweverShortItsRoundTrip) {
  const TimeNs offset = 5 * kNsPerSec;
  ClockOffsetEstimator est;
  TimeNs host = kNsPerSec;
  for (int i = 0; i < 10; ++i, host += 250 * kNsPerMs) ASSERT_TRUE(est.addProbe(1, honestProbe(host, offset, 2 * kNsPerMs)).ok());
  // The shortest round trip of the window, with a device time 3 s off: a
  // plain minimum-RTT filter would take it for the next 32 probes.
  ASSERT_TRUE(est.addProbe(1, {host, host + 100'000 + offset + 3 * kNsPerSec, host + 200'000}).ok());
  for (int i = 0; i < 3; ++i) {
    host += 250 * kNsPerMs;
    const auto e = est.estimate();
    ASSERT_TRUE(e.has_value());
    EXPECT_LE(std::abs(e->offsetNs - offset), 2 * kNsPerMs) << "probe " << i;
    EXPECT_EQ(e->disagreeing, 1u);
    ASSERT_TRUE(est.addProbe(1, honestProbe(host, offset, 2 * kNsPerMs)).ok());
  }
}

TEST(ClockOffset, ARealClockStepWinsOnceItsProbesOutnumberTheOldOnes) {
  ClockOffsetEstimator est(ClockOffsetOptions{.window = 8});
  TimeNs host = kNsPerSec;
  for (int i = 0; i < 8; ++i, host += 250 * kNsPerMs) ASSERT_TRUE(est.addProbe(1, honestProbe(host, 0, kNsPerMs)).ok());
  // The device clock jumped by 400 ms without a restart (same session).
  int probesToSwitch = 0;
  for (int i = 1; i <= 8; ++i, host += 250 * kNsPerMs) {
    ASSERT_TRUE(est.addProbe(1, honestProbe(host, 400 * kNsPerMs, kNsPerMs)).ok());
    if (probesToSwitch == 0 && std::abs(est.estimate()->offsetNs - 400 * kNsPerMs) < 2 * kNsPerMs) probesToSwitch = i;
  }
  EXPECT_EQ(probesToSwitch, 5) << "a strict majority of the 8-probe window";
}

}  // namespace
}  // namespace paonav::host
