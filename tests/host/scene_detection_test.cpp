// Detection and pose on frames of the tracker's scene renderer (the real
// marker texture, a textured background, lens distortion, blur, sensor
// noise), at several distances, tilts and noise levels.

#include <gtest/gtest.h>

#include <tuple>

#include "paonav/common/scenario.h"
#include "paonav/host/detection/marker_detector.h"
#include "paonav/host/pose/planar_pose.h"
#include "paonav/tracker/sim/scene_renderer.h"
#include "support/synthetic_frame.h"

namespace paonav::host {
namespace {

Scenario distortedScenario() {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.intrinsics.dist = {-0.12, 0.04, 0.0005, -0.0003, 0.0};
  return Scenario::fromSpec(spec).value();
}

// distance m, tilt deg, noise gray levels
class SceneDetection : public ::testing::TestWithParam<std::tuple<double, double, double>> {};

TEST_P(SceneDetection, IdCornersAndPoseOnRenderedFramesInBothModes) {
  const auto [z, tilt, noise] = GetParam();
  static const Scenario sc = distortedScenario();
  static auto renderer = tracker::sim::SceneRenderer::create(sc, 1280, 720).value();
  tracker::sim::RenderOptions ro = renderer.nominalOptions();
  ro.noiseSigma = noise;
  const Pose T = testing::facingPose(z, tilt, 35.0, 0.015, -0.01, 20.0);
  const auto f = renderer.render(T, ro, static_cast<uint64_t>(z * 100 + tilt + noise));
  ASSERT_TRUE(f.cornersInImage);
  MarkerDetectorOptions o;
  o.markerId = sc.spec().marker.id;
  const MarkerDetector det = MarkerDetector::create(o).value();

  auto full = det.detect(f.image, std::nullopt);
  ASSERT_TRUE(full.ok());
  ASSERT_TRUE(full->found) << "z " << z << " tilt " << tilt << " noise " << noise;
  MarkerCornersPx predicted = f.corners;
  for (auto& c : predicted) c += Eigen::Vector2d(-5.0, 3.0);
  auto roi = det.detect(f.image, predicted);
  ASSERT_TRUE(roi.ok());
  ASSERT_TRUE(roi->found);
  EXPECT_EQ(roi->mode, DetectionMode::kRoi);
  for (const auto* r : {&*full, &*roi}) {
    double e2 = 0.0;
    for (size_t i = 0; i < 4; ++i) e2 += (r->corners[i] - f.corners[i]).squaredNorm();
    EXPECT_LT(std::sqrt(e2 / 4), 0.4) << detectionModeName(r->mode) << " corner RMS, px";
  }
  auto pose = estimatePlanarPose(roi->corners, sc.spec().marker.sizeM, renderer.intrinsics(), T.q);
  ASSERT_TRUE(pose.ok());
  EXPECT_LT(rad2deg(angleBetween(pose->best().cameraMarker.q, T.q)), tilt < 10 ? 3.0 : 1.0);
  EXPECT_LT((pose->best().cameraMarker.t - T.t).norm(), 0.002);
}

INSTANTIATE_TEST_SUITE_P(PosesDistancesNoise, SceneDetection,
                         ::testing::Combine(::testing::Values(0.10, 0.16, 0.30), ::testing::Values(5.0, 25.0, 50.0),
                                            ::testing::Values(0.0, 2.0, 5.0)));

}  // namespace
}  // namespace paonav::host
