#include <gtest/gtest.h>

#include <random>

#include "paonav/common/rotation.h"

namespace paonav {
namespace {

Quat randomQuat(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Quat q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

TEST(Rotation, ExpLogRoundTripOverThousandsOfRotations) {
  std::mt19937_64 rng(42);
  for (int i = 0; i < 5000; ++i) {
    const Quat q = randomQuat(rng);
    const Vec3 r = logQuat(q);
    EXPECT_LE(r.norm(), kPi + 1e-12);
    EXPECT_LT(angleBetween(expQuat(r), q), 1e-9) << "i=" << i;
    const Mat3 R = q.toRotationMatrix();
    EXPECT_LT((expSO3(logSO3(R)) - R).norm(), 1e-9);
  }
}

TEST(Rotation, LogIsStableNearPi) {
  for (double eps : {1e-3, 1e-6, 1e-9, 0.0}) {
    const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
    const Mat3 R = expSO3(axis * (kPi - eps));
    const Vec3 r = logSO3(R);
    EXPECT_NEAR(r.norm(), kPi - eps, 1e-7);
    EXPECT_GT(std::abs(r.normalized().dot(axis)), 1.0 - 1e-9);
  }
}

TEST(Rotation, LogIsStableNearIdentity) {
  const Vec3 small(1e-10, -2e-10, 3e-10);
  EXPECT_LT((logQuat(expQuat(small)) - small).norm(), 1e-15);
  EXPECT_EQ(logQuat(Quat::Identity()).norm(), 0.0);
}

TEST(Rotation, QAndMinusQAreTheSameRotation) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 1000; ++i) {
    const Quat q = randomQuat(rng);
    const Quat m(-q.w(), -q.x(), -q.y(), -q.z());
    EXPECT_LT(angleBetween(q, m), 1e-6);
    EXPECT_LT((logQuat(q) - logQuat(m)).norm(), 1e-9);
    const Quat a = alignSign(m, q);
    EXPECT_GE(a.dot(q), 0.0);
    EXPECT_GE(canonical(m).w(), 0.0);
  }
}

TEST(Rotation, SlerpHitsEndpointsAndTakesTheShortArc) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 1000; ++i) {
    const Quat a = randomQuat(rng);
    Quat b = randomQuat(rng);
    if (i % 2) b = Quat(-b.w(), -b.x(), -b.y(), -b.z());  // sign must not matter
    EXPECT_LT(angleBetween(slerp(a, b, 0.0), a), 1e-6);
    EXPECT_LT(angleBetween(slerp(a, b, 1.0), b), 1e-6);
    const double total = angleBetween(a, b);
    const Quat mid = slerp(a, b, 0.5);
    EXPECT_NEAR(angleBetween(a, mid), total / 2, 1e-6);
    EXPECT_NEAR(angleBetween(mid, b), total / 2, 1e-6);
  }
}

TEST(Rotation, AverageRecoversTheMeanOfNoisySamplesWithMixedSigns) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, deg2rad(0.5));
  const Quat truth = randomQuat(rng);
  std::vector<Quat> qs;
  for (int i = 0; i < 400; ++i) {
    Quat q = truth * expQuat(Vec3(n(rng), n(rng), n(rng)));
    if (i % 3 == 0) q = Quat(-q.w(), -q.x(), -q.y(), -q.z());
    qs.push_back(q);
  }
  auto avg = averageQuaternions(qs);
  ASSERT_TRUE(avg.ok());
  EXPECT_LT(rad2deg(angleBetween(avg->mean, truth)), 0.1);
  EXPECT_EQ(avg->used, 400);
}

TEST(Rotation, RobustAverageDropsOutliers) {
  const Quat truth = expQuat(Vec3(0.2, -0.1, 0.4));
  std::vector<Quat> qs(50, truth);
  for (int i = 0; i < 5; ++i) qs.push_back(truth * expQuat(Vec3(0.0, deg2rad(30.0), 0.0)));
  auto plain = averageQuaternions(qs);
  AverageOptions o;
  o.outlierRad = deg2rad(5.0);
  auto robust = averageQuaternions(qs, {}, o);
  ASSERT_TRUE(plain.ok() && robust.ok());
  EXPECT_GT(rad2deg(angleBetween(plain->mean, truth)), 1.0);
  EXPECT_LT(rad2deg(angleBetween(robust->mean, truth)), 1e-6);
  EXPECT_EQ(robust->used, 50);
}

TEST(Rotation, AverageRejectsBadInput) {
  EXPECT_FALSE(averageQuaternions({}).ok());
  std::vector<Quat> bad{Quat(1, 0, 0, 0), Quat(2, 0, 0, 0)};
  auto r = averageQuaternions(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST(Rotation, QuatFromWxyzValidates) {
  EXPECT_TRUE(quatFromWxyz(1, 0, 0, 0).ok());
  EXPECT_FALSE(quatFromWxyz(0.5, 0, 0, 0).ok());
  EXPECT_FALSE(quatFromWxyz(std::nan(""), 0, 0, 0).ok());
}

TEST(Rotation, NearestRotationIsProperAndExactForRotations) {
  std::mt19937_64 rng(5);
  const Mat3 R = randomQuat(rng).toRotationMatrix();
  EXPECT_LT((nearestRotation(R) - R).norm(), 1e-12);
  const Mat3 N = nearestRotation(R + 0.01 * Mat3::Ones());
  EXPECT_NEAR(N.determinant(), 1.0, 1e-12);
  EXPECT_LT((N.transpose() * N - Mat3::Identity()).norm(), 1e-12);
}

}  // namespace
}  // namespace paonav
