// Planar pose: both IPPE solutions, the IMU prediction resolving flips.

#include <gtest/gtest.h>

#include <random>

#include "paonav/host/pose/planar_pose.h"
#include "support/synthetic_frame.h"

namespace paonav::host {
namespace {

std::array<Eigen::Vector2d, 4> project(const CameraIntrinsics& k, const Pose& T, double s) {
  std::array<Eigen::Vector2d, 4> c;
  const auto obj = markerCorners(s);
  for (size_t i = 0; i < 4; ++i) c[i] = *k.project(T.apply(obj[i]));
  return c;
}

TEST(PlanarPose, RecoversAnExactPoseWithTwoSolutions) {
  const CameraIntrinsics k;
  const Pose T = testing::facingPose(0.18, 35.0, 20.0, 0.02, -0.01, 15.0);
  auto r = estimatePlanarPose(project(k, T, 0.035), 0.035, k, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->count, 2);
  EXPECT_LT(rad2deg(angleBetween(r->best().cameraMarker.q, T.q)), 1e-4);
  EXPECT_LT((r->best().cameraMarker.t - T.t).norm(), 1e-7);
  EXPECT_LT(r->best().reprojectionErrorPx, 1e-6);
  EXPECT_FALSE(r->ambiguous);
  EXPECT_FALSE(r->poor);
  EXPECT_TRUE(r->usable());
  EXPECT_GT(r->solutions[1].reprojectionErrorPx, r->solutions[0].reprojectionErrorPx);
}

// A small marker far away and nearly frontal: noise of 0.3 px makes plain
// IPPE's lowest-error choice flip between the two solutions; the IMU
// prediction (truth within 1 deg) never lets ours flip.
TEST(PlanarPose, ThePredictionResolvesNearFrontalFlipsThatFoolPlainIppe) {
  CameraIntrinsics k;
  const double s = 0.035;
  const Pose T = testing::facingPose(0.45, 8.0, 60.0, 0.01, 0.005);
  std::mt19937 rng(11);
  std::normal_distribution<double> px(0.0, 0.3), deg(0.0, 0.6);
  int plainFlips = 0, ourFlips = 0, choseByImu = 0;
  double plainWorst = 0.0, ourWorst = 0.0;
  const int trials = 300;
  for (int i = 0; i < trials; ++i) {
    auto c = project(k, T, s);
    for (auto& p : c) p += Eigen::Vector2d(px(rng), px(rng));
    const Quat predicted = (T.q * expQuat(Vec3(deg(rng), deg(rng), deg(rng)) * kRadPerDeg)).normalized();
    auto plain = estimatePlanarPose(c, s, k, std::nullopt);
    auto ours = estimatePlanarPose(c, s, k, predicted);
    ASSERT_TRUE(plain.ok() && ours.ok());
    // The right solution is the one closer to the truth; a flip is choosing the other.
    const auto wrong = [&](const PlanarPoseResult& r) {
      if (r.count < 2) return false;
      const double dc = angleBetween(r.best().cameraMarker.q, T.q);
      const double dother = angleBetween(r.solutions[static_cast<size_t>(1 - r.chosen)].cameraMarker.q, T.q);
      return dc > dother;
    };
    plainWorst = std::max(plainWorst, rad2deg(angleBetween(plain->best().cameraMarker.q, T.q)));
    ourWorst = std::max(ourWorst, rad2deg(angleBetween(ours->best().cameraMarker.q, T.q)));
    if (wrong(*plain)) ++plainFlips;
    if (wrong(*ours)) ++ourFlips;
    if (ours->choseByPrediction) ++choseByImu;
  }
  std::printf("near-frontal, %d trials: plain IPPE flips %d (worst %.1f deg), ours %d (worst %.1f deg), IMU overruled %d\n",
              trials, plainFlips, plainWorst, ourFlips, ourWorst, choseByImu);
  EXPECT_GE(plainFlips, 5) << "the scenario must actually flip plain IPPE";
  EXPECT_EQ(ourFlips, 0);
  EXPECT_EQ(choseByImu, plainFlips);
}

TEST(PlanarPose, FlagsAmbiguousAndPoorSolutions) {
  const CameraIntrinsics k;
  const Pose frontal = testing::facingPose(0.45, 0.0);
  auto c = project(k, frontal, 0.035);
  auto amb = estimatePlanarPose(c, 0.035, k, std::nullopt);
  ASSERT_TRUE(amb.ok());
  c[0] += Eigen::Vector2d(0.2, 0.0);
  amb = estimatePlanarPose(c, 0.035, k, std::nullopt);
  EXPECT_TRUE(amb->ambiguous);
  EXPECT_FALSE(amb->usable());

  auto bad = project(k, testing::facingPose(0.2, 30.0), 0.035);
  bad[1] += Eigen::Vector2d(20.0, 12.0);
  auto poor = estimatePlanarPose(bad, 0.035, k, std::nullopt);
  ASSERT_TRUE(poor.ok());
  EXPECT_TRUE(poor->poor);
  EXPECT_FALSE(poor->usable());
}

TEST(PlanarPose, RejectsNonFiniteInput) {
  const CameraIntrinsics k;
  auto c = project(k, testing::facingPose(0.2, 30.0), 0.035);
  c[2].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(estimatePlanarPose(c, 0.035, k, std::nullopt).error().code, ErrorCode::kInvalidArgument);
  auto d = project(k, testing::facingPose(0.2, 30.0), 0.035);
  EXPECT_EQ(estimatePlanarPose(d, 0.0, k, std::nullopt).error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace paonav::host
