// The frozen-IMU check (imu_freeze_check.h): a quaternion that stops
// following its own gyro is frozen whatever sub-resolution changes it shows,
// a sample repeated bit for bit is frozen even with a still gyro, and real
// motion (steady, back and forth, or a still chip's gyro noise) never is.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "paonav/daemon/imu_freeze_check.h"

namespace paonav::daemon {
namespace {

constexpr TimeNs kPeriod = 10 * kNsPerMs;  // 100 Hz, as the marker sends

// A still gyro's noise: +-0.1 deg/s per axis, different at every sample.
Vec3 noise(int i) {
  return Vec3(std::sin(12.9898 * i), std::sin(78.233 * i + 1.0), std::sin(37.719 * i + 2.0)) * deg2rad(0.1);
}

struct FeedResult {
  bool everFrozen = false;
  bool frozenAtEnd = false;
  std::string reason;
};

// Feeds `seconds` of samples: orientation(i) and rate(i) at sample i (the
// rate lambdas say `-> Vec3`: an Eigen sum returned by value would refer to
// temporaries gone at the return).
FeedResult feed(ImuFreezeCheck& c, double seconds, const std::function<Quat(int)>& q, const std::function<Vec3(int)>& w,
         int first = 0) {
  FeedResult r;
  const int n = static_cast<int>(seconds * 100);
  for (int i = first; i < first + n; ++i) {
    c.add(i * kPeriod, q(i), w(i), std::nullopt);
    if (c.frozen()) {
      r.everFrozen = true;
      r.reason = c.reason();
    }
  }
  r.frozenAtEnd = c.frozen();
  return r;
}

// Turning about z at rateDegS: R_R_I and its gyro agree.
Quat turning(int i, double rateDegS) { return expQuat(Vec3(0, 0, deg2rad(rateDegS * i * 0.01))); }

TEST(ImuFreezeCheck, AnImuThatFollowsItsGyroIsNotFrozen) {
  ImuFreezeCheck c({});
  const FeedResult r = feed(c, 3.0, [](int i) { return turning(i, 20.0); }, [](int i) -> Vec3 { return Vec3(0, 0, deg2rad(20.0)) + noise(i); });
  EXPECT_FALSE(r.everFrozen) << r.reason;
}

TEST(ImuFreezeCheck, ATremorThatReturnsWithinTheWindowIsNotFrozen) {
  // 1 deg at 3.33 Hz: the window holds whole periods, so the net turn the
  // gyro predicts is as small as the quaternion's.
  ImuFreezeCheck c({});
  const double w = 2 * kPi * 10.0 / 3.0;
  const FeedResult r = feed(
      c, 3.0, [&](int i) { return expQuat(Vec3(0, 0, deg2rad(1.0) * std::sin(w * i * 0.01))); },
      [&](int i) -> Vec3 { return Vec3(0, 0, deg2rad(1.0) * w * std::cos(w * i * 0.01)) + noise(i); });
  EXPECT_FALSE(r.everFrozen) << r.reason;
}

TEST(ImuFreezeCheck, AStillChipWithGyroNoiseIsNotFrozen) {
  ImuFreezeCheck c({});
  const Quat still = expQuat(Vec3(0.1, 0.2, 0.3));
  const FeedResult r = feed(c, 3.0, [&](int) { return still; }, noise);
  EXPECT_FALSE(r.everFrozen) << r.reason;
}

TEST(ImuFreezeCheck, AStuckQuaternionWithSubResolutionJitterIsFrozen) {
  ImuFreezeCheck c({});
  const Quat stuck = expQuat(Vec3(0.1, 0.2, 0.3));
  const FeedResult r = feed(
      c, 1.0,
      [&](int i) {
        Quat q = stuck;
        if (i % 2) q.x() += 1e-12;
        return q;
      },
      [](int i) -> Vec3 { return Vec3(0, 0, deg2rad(8.0)) + noise(i); });
  EXPECT_TRUE(r.frozenAtEnd);
  EXPECT_NE(r.reason.find("frozen"), std::string::npos) << r.reason;
}

TEST(ImuFreezeCheck, AQuaternionAlternatingBetweenTwoValuesIsFrozen) {
  // Two orientations 0.5 deg apart: it changes at every sample but does not
  // follow a gyro that turns 8 deg/s.
  ImuFreezeCheck c({});
  const Quat a = expQuat(Vec3(0.1, 0.2, 0.3)), b = a * expQuat(Vec3(0, 0, deg2rad(0.5)));
  const FeedResult r = feed(c, 1.0, [&](int i) { return i % 2 ? b : a; }, [](int i) -> Vec3 { return Vec3(0, 0, deg2rad(8.0)) + noise(i); });
  EXPECT_TRUE(r.frozenAtEnd) << "last reason: " << r.reason;
}

TEST(ImuFreezeCheck, AWhollyRepeatedSampleIsFrozenEvenWithAStillGyro) {
  ImuFreezeCheck c({});
  const Quat stuck = expQuat(Vec3(0.1, 0.2, 0.3));
  const Vec3 rate = noise(7);
  FeedResult r = feed(c, 0.25, [&](int) { return stuck; }, [&](int) { return rate; });
  EXPECT_FALSE(r.everFrozen) << "frozen before a whole window of repeats: " << r.reason;
  r = feed(c, 0.2, [&](int) { return stuck; }, [&](int) { return rate; }, 25);
  EXPECT_TRUE(r.frozenAtEnd);
  EXPECT_NE(r.reason.find("repeated"), std::string::npos) << r.reason;
  // The chip comes back: the next differing sample ends it.
  c.add(45 * kPeriod, stuck, noise(45), std::nullopt);
  EXPECT_FALSE(c.frozen()) << c.reason();
}

TEST(ImuFreezeCheck, AChangedGravityVectorBreaksARunOfRepeats) {
  ImuFreezeCheck c({});
  const Quat q = Quat::Identity();
  for (int i = 0; i < 60; ++i) c.add(i * kPeriod, q, Vec3::Zero(), Vec3(0, 0, 9.81 + 1e-3 * (i % 2)));
  EXPECT_FALSE(c.frozen()) << c.reason();
  for (int i = 60; i < 120; ++i) c.add(i * kPeriod, q, Vec3::Zero(), Vec3(0, 0, 9.81));
  EXPECT_TRUE(c.frozen());
}

TEST(ImuFreezeCheck, AGapInTheSamplesStartsTheWindowAgain) {
  // Increments are not composed across a gap: a quaternion that jumped over
  // it cannot be compared with the gyro, and no window is full yet after it.
  ImuFreezeCheck c({});
  const Quat stuck = expQuat(Vec3(0.1, 0.2, 0.3));
  (void)feed(c, 1.0, [&](int) { return stuck; }, [](int i) -> Vec3 { return Vec3(0, 0, deg2rad(8.0)) + noise(i); });
  ASSERT_TRUE(c.frozen());
  c.add(200 * kPeriod, stuck, Vec3(0, 0, deg2rad(8.0)), std::nullopt);  // 1 s later
  EXPECT_FALSE(c.frozen()) << c.reason();
  c.reset();
  EXPECT_FALSE(c.frozen());
}

}  // namespace
}  // namespace paonav::daemon
