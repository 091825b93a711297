// Planar pose: both IPPE solutions, the IMU prediction resolving flips.

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include <Eigen/Eigenvalues>

#include "paonav/host/fusion/orientation_filter.h"  // chiSquareQuantile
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

// Corners accurate to a tenth of a pixel give a near-frontal pair small
// residuals whose ratio often clears minIppeRatio by chance. The evidence
// (the residuals' chi-square difference at the corner noise) calls a pair
// ambiguous when its residuals differ by noise only, and scales with the
// corner noise assumed. A tilted marker with the same corners is decided.
TEST(PlanarPose, ANearFrontalPairIsAmbiguousWhenItsResidualsDifferByNoiseOnly) {
  const CameraIntrinsics k;
  std::mt19937 rng(5);
  std::normal_distribution<double> px(0.0, 0.1);
  PlanarPoseOptions po;
  po.cornerSigmaPx = 0.1;
  PlanarPoseOptions coarse = po;
  coarse.cornerSigmaPx = 0.2;
  int ratioClear = 0, flagged = 0, tiltedDecided = 0;
  const int trials = 400;
  for (int i = 0; i < trials; ++i) {
    auto frontal = project(k, testing::facingPose(0.6, 1.0, 40.0), 0.035);
    auto tilted = project(k, testing::facingPose(0.2, 30.0, 40.0), 0.035);
    for (auto* c : {&frontal, &tilted})
      for (auto& p : *c) p += Eigen::Vector2d(px(rng), px(rng));
    auto f = estimatePlanarPose(frontal, 0.035, k, std::nullopt, po);
    auto t = estimatePlanarPose(tilted, 0.035, k, std::nullopt, po);
    ASSERT_TRUE(f.ok() && t.ok());
    tiltedDecided += !t->ambiguous;
    if (f->count < 2 || f->ippeRatio < po.minIppeRatio) continue;
    ++ratioClear;
    flagged += f->ambiguous;
    EXPECT_EQ(f->ambiguous, f->ippeEvidenceChi2 < po.minIppeEvidenceChi2);
    // Twice the corner noise: a quarter of the evidence, unless the residual
    // itself sets the noise.
    auto c = estimatePlanarPose(frontal, 0.035, k, std::nullopt, coarse);
    ASSERT_TRUE(c.ok());
    if (f->best().cornerSigmaPx == po.cornerSigmaPx && c->best().cornerSigmaPx == coarse.cornerSigmaPx)
      EXPECT_NEAR(c->ippeEvidenceChi2, f->ippeEvidenceChi2 / 4.0, 1e-9 * f->ippeEvidenceChi2);
  }
  std::printf("near-frontal at 0.6 m, 0.1 px: error ratio clear in %d of %d, of those ambiguous by evidence %d; tilted "
              "decided in %d\n", ratioClear, trials, flagged, tiltedDecided);
  EXPECT_GT(flagged, 0) << "a clear error ratio alone must not decide";
  EXPECT_LT(flagged, ratioClear) << "the evidence test must not call every near-frontal pair ambiguous";
  EXPECT_EQ(tiltedDecided, trials);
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

namespace paonav::host {
namespace {

struct CovCase {
  double z, tiltDeg, axisDeg, sigmaPx;
};

class PlanarPoseCovariance : public ::testing::TestWithParam<CovCase> {};

// The Jacobian covariance predicts the spread of the IPPE orientation under
// corner noise: over many noisy corner sets its NEES averages 3 (within the
// chi-square 95 % bounds of the mean), and the tilt axes are far less certain
// than the rotation about the marker's normal.
TEST_P(PlanarPoseCovariance, PredictsTheOrientationErrorOfNoisyCorners) {
  const CovCase c = GetParam();
  const CameraIntrinsics k;
  const double s = 0.035;
  const Pose T = testing::facingPose(c.z, c.tiltDeg, c.axisDeg, 0.01, -0.01, 10.0);
  std::mt19937 rng(17);
  std::normal_distribution<double> px(0.0, c.sigmaPx);
  PlanarPoseOptions po;
  po.cornerSigmaPx = c.sigmaPx;
  const int trials = 2000;
  double nees = 0.0;
  Mat3 cov = Mat3::Zero();
  for (int i = 0; i < trials; ++i) {
    auto corners = project(k, T, s);
    for (auto& p : corners) p += Eigen::Vector2d(px(rng), px(rng));
    auto r = estimatePlanarPose(corners, s, k, T.q, po);  // the truth picks the solution
    ASSERT_TRUE(r.ok());
    const Vec3 e = logQuat(T.q * r->best().cameraMarker.q.conjugate());
    const Mat3& P = r->best().rotationCovariance;
    ASSERT_GT(P.determinant(), 0.0);
    nees += e.dot(P.ldlt().solve(e));
    cov += P;
  }
  nees /= trials;
  cov /= trials;
  const double lo = chiSquareQuantile(3 * trials, 0.025) / trials, hi = chiSquareQuantile(3 * trials, 0.975) / trials;
  Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
  const Vec3 sd = es.eigenvalues().cwiseSqrt() * kDegPerRad;
  std::printf("z %.2f m, tilt %.0f deg, %.2f px: mean NEES %.3f in [%.3f, %.3f], sigma axes %.3f %.3f %.3f deg\n", c.z,
              c.tiltDeg, c.sigmaPx, nees, lo, hi, sd(0), sd(1), sd(2));
  // The bound allows for the 1 % of trials whose residual inflates sigma.
  EXPECT_GE(nees, lo - 0.1);
  EXPECT_LE(nees, hi);
  EXPECT_GT(sd(2) / sd(0), 2.0) << "anisotropic: tilt vs normal";
}

INSTANTIATE_TEST_SUITE_P(Poses, PlanarPoseCovariance,
                         ::testing::Values(CovCase{0.16, 25.0, 30.0, 0.25}, CovCase{0.30, 40.0, 70.0, 0.5},
                                           CovCase{0.20, 10.0, 0.0, 0.3}));
// Not covered, measured: near-frontal (10 deg) at 1 px the tilt sigma reaches
// 2.8 deg, the two IPPE minima merge and the linearisation understates the
// error (mean NEES 3.8): there the innovation gate and the IMU carry the filter.

TEST(PlanarPose, CovarianceIsAnErrorForABadSigmaAndGrowsWithIt) {
  const CameraIntrinsics k;
  const Pose T = testing::facingPose(0.18, 30.0);
  EXPECT_EQ(planarPoseCovariance(T, 0.035, k, 0.0).error().code, ErrorCode::kInvalidArgument);
  const auto a = planarPoseCovariance(T, 0.035, k, 0.3).value();
  const auto b = planarPoseCovariance(T, 0.035, k, 0.6).value();
  EXPECT_NEAR(b(0, 0) / a(0, 0), 4.0, 1e-9);
  PlanarPoseOptions po;
  po.cornerSigmaPx = -1.0;
  EXPECT_EQ(estimatePlanarPose(project(k, T, 0.035), 0.035, k, std::nullopt, po).error().code,
            ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace paonav::host
