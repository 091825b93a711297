// The corner noise measured from the poses' residuals (pose/corner_noise.h).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "paonav/host/pose/corner_noise.h"
#include "paonav/host/pose/planar_pose.h"
#include "support/synthetic_frame.h"

namespace paonav::host {
namespace {

// Poses fitted to corners with known noise: the estimate starts at the
// configured figure and converges to the true noise (within the precision
// of its window), whichever side the configured figure was on.
TEST(CornerNoise, ConvergesFromTheConfiguredFigureToTheNoiseOfTheCorners) {
  const CameraIntrinsics k;
  const auto obj = markerCorners(0.035);
  for (double truth : {0.04, 0.6}) {
    CornerNoiseEstimate est(CornerNoiseOptions{.priorSigmaPx = 0.25, .systematicPx = 0.0});
    EXPECT_DOUBLE_EQ(est.sigmaPx(), 0.25);
    std::mt19937 rng(3);
    std::normal_distribution<double> px(0.0, truth);
    for (int i = 0; i < 300; ++i) {
      const Pose T = testing::facingPose(0.18, 20.0 + (i % 7), 10.0 * (i % 5));
      std::array<Eigen::Vector2d, 4> c;
      for (size_t j = 0; j < 4; ++j) c[j] = *k.project(T.apply(obj[j])) + Eigen::Vector2d(px(rng), px(rng));
      PlanarPoseOptions po;
      po.cornerSigmaPx = est.sigmaPx();
      auto r = estimatePlanarPose(c, 0.035, k, T.q, po);
      ASSERT_TRUE(r.ok());
      est.add(r->best().reprojectionErrorPx);
    }
    std::printf("corners %.2f px: estimated %.3f px from %zu poses\n", truth, est.sigmaPx(), est.poses());
    EXPECT_NEAR(est.sigmaPx(), truth, 0.35 * truth);
  }
}

TEST(CornerNoise, IgnoresNonFiniteResidualsAndKeepsItsFloor) {
  CornerNoiseEstimate est(CornerNoiseOptions{.priorSigmaPx = 0.2, .priorPoses = 0.0, .systematicPx = 0.0});
  est.add(std::numeric_limits<double>::quiet_NaN());
  est.add(-1.0);
  EXPECT_EQ(est.poses(), 0u);
  EXPECT_DOUBLE_EQ(est.sigmaPx(), 0.2);
  for (int i = 0; i < 10; ++i) est.add(0.0);
  EXPECT_DOUBLE_EQ(est.sigmaPx(), CornerNoiseOptions{}.minSigmaPx);
  // The part no residual shows is added in quadrature.
  CornerNoiseEstimate withBias(CornerNoiseOptions{.priorPoses = 0.0, .systematicPx = 0.07});
  for (int i = 0; i < 10; ++i) withBias.add(0.03 / std::sqrt(2.0));
  EXPECT_NEAR(withBias.sigmaPx(), std::hypot(0.03, 0.07), 1e-12);
}

}  // namespace
}  // namespace paonav::host
