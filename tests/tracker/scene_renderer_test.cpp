// The simulated camera must be a faithful camera: OpenCV's own detector finds
// the rendered marker's corners where the projection model says they are.

#include <gtest/gtest.h>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "paonav/common/scenario.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace paonav::tracker::sim {
namespace {

struct Detection {
  bool found = false;
  std::array<cv::Point2f, 4> corners;
  int others = 0;  // markers found with another id
};

Detection detect(const cv::Mat& image, const std::string& dictName, int id) {
  auto dict = cv::aruco::getPredefinedDictionary(*arucoDictionaryId(dictName));
  auto params = cv::aruco::DetectorParameters::create();
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  cv::aruco::detectMarkers(image, dict, corners, ids, params);
  Detection d;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] != id) {
      ++d.others;
      continue;
    }
    std::vector<cv::Point2f> c = corners[i];
    // cornerSubPix pulls a blurred convex corner inwards (about 0.2 px at
    // 0.7 px blur with a 11x11 window, also on an ideal area-sampled image);
    // a 15x15 window halves that bias and still fits inside one marker cell.
    cv::cornerSubPix(image, c, cv::Size(7, 7), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
    d.found = true;
    for (int k = 0; k < 4; ++k) d.corners[k] = c[k];
  }
  return d;
}

// The marker facing the camera (z_A towards it), tilted by (rx, ry) degrees,
// at (x, y, z) metres in C.
Pose facingPose(double x, double y, double z, double rxDeg, double ryDeg, double rzDeg = 0) {
  const Mat3 r = rotX(deg2rad(rxDeg)) * rotY(deg2rad(ryDeg)) * rotZ(deg2rad(rzDeg)) * rotX(kPi);
  return {Quat(r), Vec3(x, y, z)};
}

Scenario distortedScenario() {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.intrinsics.dist = {-0.12, 0.06, 0.0008, -0.0005, -0.01};
  return *Scenario::fromSpec(spec);
}

struct PoseCase {
  const char* name;
  double x, y, z, rx, ry, rz;
  bool distorted;
};

void PrintTo(const PoseCase& c, std::ostream* os) { *os << c.name; }

class RenderedCornersTest : public ::testing::TestWithParam<PoseCase> {};

TEST_P(RenderedCornersTest, DetectedCornersLieWithinAThirdOfAPixelOfTheProjection) {
  const PoseCase& c = GetParam();
  const Scenario scenario = c.distorted ? distortedScenario() : Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok()) << renderer.error().describe();
  const RenderOptions options = renderer->nominalOptions();
  // Several noise draws: the bound must hold frame after frame, not by luck.
  for (uint64_t frame = 0; frame < 3; ++frame) {
    const RenderedFrame f = renderer->render(facingPose(c.x, c.y, c.z, c.rx, c.ry, c.rz), options, frame);
    ASSERT_TRUE(f.cornersInImage);
    ASSERT_TRUE(f.markerDrawn);
    ASSERT_EQ(f.image.type(), CV_8UC1);
    ASSERT_TRUE(f.image.isContinuous());
    const Detection d = detect(f.image, scenario.spec().marker.dictionary, scenario.spec().marker.id);
    ASSERT_TRUE(d.found) << c.name << " frame " << frame;
    EXPECT_EQ(d.others, 0);
    for (int k = 0; k < 4; ++k) {
      const double err = std::hypot(d.corners[k].x - f.corners[k].x(), d.corners[k].y - f.corners[k].y());
      EXPECT_LT(err, 0.3) << c.name << " frame " << frame << " corner " << k << " detected (" << d.corners[k].x
                          << ", " << d.corners[k].y << ") true (" << f.corners[k].x() << ", " << f.corners[k].y()
                          << ")";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Poses, RenderedCornersTest,
    ::testing::Values(PoseCase{"frontal_16cm", 0.0, 0.0, 0.16, 0, 0, 0, false},
                      PoseCase{"tilted_25deg", 0.01, -0.005, 0.16, 25, 0, 0, false},
                      PoseCase{"tilted_two_axes", -0.02, 0.01, 0.18, 20, -30, 10, false},
                      PoseCase{"far_30cm", 0.04, 0.02, 0.30, -15, 15, 40, false},
                      PoseCase{"near_11cm", 0.0, 0.0, 0.11, 10, 10, 0, false},
                      PoseCase{"off_centre_distorted", 0.07, 0.035, 0.20, 15, -20, 0, true},
                      PoseCase{"frontal_distorted", -0.05, -0.02, 0.17, 0, 0, 5, true}),
    [](const ::testing::TestParamInfo<PoseCase>& i) { return std::string(i.param.name); });

// The renderer's own accuracy, free of any detector's bias: the sub-pixel
// position of the black square's left edge, from the integrated intensity
// across it along one row (exact for any symmetric blur), matches the
// projection of the edge's midpoint, with and without lens distortion.
class RenderedEdgeTest : public ::testing::TestWithParam<bool> {};

TEST_P(RenderedEdgeTest, EdgesAreRenderedWhereTheProjectionPutsThem) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.intrinsics.dist = GetParam() ? std::array<double, 5>{-0.12, 0.06, 0.0008, -0.0005, -0.01}
                                           : std::array<double, 5>{0, 0, 0, 0, 0};
  const Scenario scenario = *Scenario::fromSpec(spec);
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok());
  RenderOptions o = renderer->nominalOptions();
  o.noiseSigma = 0;
  const double paper = spec.camera.paperGray, ink = spec.camera.inkGray;
  const double h = spec.marker.sizeM / 2;
  for (double x : {0.0005, 0.00123, -0.0031})
    for (double z : {0.16, 0.2337, 0.3}) {
      const Pose pose = facingPose(x, 0.0, z, 0, 0);
      const RenderedFrame f = renderer->render(pose, o, 0);
      const auto mid = renderer->intrinsics().project(pose.apply(Vec3(-h, 0, 0)));
      ASSERT_TRUE(mid.has_value());
      const int row = static_cast<int>(std::lround(mid->y()));
      const int u0 = static_cast<int>(std::floor(mid->x())) - 8;
      double paperShare = 0;
      for (int u = u0; u <= u0 + 16; ++u) paperShare += (f.image.at<uchar>(row, u) - ink) / (paper - ink);
      EXPECT_NEAR(u0 - 0.5 + paperShare, mid->x(), 0.05) << "x " << x << " z " << z;
    }
}

INSTANTIATE_TEST_SUITE_P(Lenses, RenderedEdgeTest, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) { return i.param ? "distorted" : "pinhole"; });

TEST(SceneRendererTest, ScenarioRenderFindsTheMarkerAtTrackingStart) {
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok());
  const TimeNs t0 = scenario.trackingStart();
  const RenderedFrame f = renderer->render(t0, 100);
  EXPECT_EQ(f.scenarioTime, t0);
  EXPECT_TRUE(f.markerDrawn);
  const Detection d = detect(f.image, scenario.spec().marker.dictionary, scenario.spec().marker.id);
  ASSERT_TRUE(d.found);
  for (int k = 0; k < 4; ++k)
    EXPECT_LT(std::hypot(d.corners[k].x - f.corners[k].x(), d.corners[k].y - f.corners[k].y()), 0.3);
}

TEST(SceneRendererTest, FullOcclusionHidesTheMarker) {
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok());
  RenderOptions o = renderer->nominalOptions();
  o.occludedFraction = 1.0;
  for (int side = 0; side < 4; ++side) {
    o.occlusionSide = static_cast<OcclusionSide>(side);
    const RenderedFrame f = renderer->render(facingPose(0, 0, 0.16, 10, 5), o, 3);
    EXPECT_DOUBLE_EQ(f.occludedFraction, 1.0);
    const Detection d = detect(f.image, scenario.spec().marker.dictionary, scenario.spec().marker.id);
    EXPECT_FALSE(d.found) << "side " << side;
  }
}

TEST(SceneRendererTest, PartialOcclusionHidesTheMarkerFromTheDetector) {
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok());
  RenderOptions o = renderer->nominalOptions();
  const Pose pose = facingPose(0, 0, 0.16, 10, 5);
  ASSERT_TRUE(detect(renderer->render(pose, o, 1).image, "DICT_4X4_50", 7).found);
  for (double fraction : {0.3, 0.5}) {
    o.occludedFraction = fraction;
    const RenderedFrame f = renderer->render(pose, o, 1);
    EXPECT_FALSE(detect(f.image, "DICT_4X4_50", 7).found) << "fraction " << fraction;
  }
}

TEST(SceneRendererTest, OccluderCoversTheRequestedFractionOfTheMarker) {
  // Noise and blur off: compare against the unoccluded rendering inside the
  // true marker quadrilateral and count the pixels the glove changed.
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 1280, 720);
  ASSERT_TRUE(renderer.ok());
  RenderOptions o = renderer->nominalOptions();
  o.noiseSigma = 0;
  o.blurSigmaPx = 0;
  const Pose pose = facingPose(0, 0, 0.16, 0, 0);
  const RenderedFrame clear = renderer->render(pose, o, 0);
  std::vector<cv::Point> quad;
  for (const auto& c : clear.corners) quad.emplace_back(static_cast<int>(c.x()), static_cast<int>(c.y()));
  cv::Mat mask = cv::Mat::zeros(clear.image.size(), CV_8U);
  cv::fillConvexPoly(mask, quad, cv::Scalar(255));
  for (double fraction : {0.25, 0.5, 0.75}) {
    o.occludedFraction = fraction;
    o.occlusionSide = OcclusionSide::kTop;
    const RenderedFrame f = renderer->render(pose, o, 0);
    cv::Mat glove;
    cv::inRange(f.image, cv::Scalar(170), cv::Scalar(186), glove);
    cv::Mat covered = glove & mask;
    const double share = cv::countNonZero(covered) / static_cast<double>(cv::countNonZero(mask));
    EXPECT_NEAR(share, fraction, 0.08) << "fraction " << fraction;
  }
}

TEST(SceneRendererTest, IsDeterministicForSeedAndFrameIndex) {
  const Scenario scenario = Scenario::builtIn();
  auto a = SceneRenderer::create(scenario, 640, 360);
  auto b = SceneRenderer::create(scenario, 640, 360);
  ASSERT_TRUE(a.ok() && b.ok());
  const TimeNs t = scenario.trackingStart();
  const cv::Mat fa = a->render(t, 42).image;
  b->render(t, 41);  // a different history must not matter
  const cv::Mat fb = b->render(t, 42).image;
  EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0);
  const cv::Mat fc = a->render(t, 43).image;
  EXPECT_GT(cv::norm(fa, fc, cv::NORM_L1), 0.0) << "the noise must change from frame to frame";
}

TEST(SceneRendererTest, BlackoutFaultGivesABlackFrame) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.faults.push_back({FaultKind::kCameraBlackout, secToNs(1.0), secToNs(0.5), 1});
  const Scenario scenario = *Scenario::fromSpec(spec);
  auto renderer = SceneRenderer::create(scenario, 320, 240);
  ASSERT_TRUE(renderer.ok());
  const RenderedFrame dark = renderer->render(secToNs(1.2), 1);
  EXPECT_TRUE(dark.blackout);
  EXPECT_EQ(cv::countNonZero(dark.image), 0);
  const RenderedFrame lit = renderer->render(secToNs(1.6), 2);
  EXPECT_FALSE(lit.blackout);
  EXPECT_GT(cv::mean(lit.image)[0], 50.0);
}

TEST(SceneRendererTest, ExposureAndBrightnessScaleTheImage) {
  auto renderer = SceneRenderer::create(Scenario::builtIn(), 320, 240);
  ASSERT_TRUE(renderer.ok());
  RenderOptions o = renderer->nominalOptions();
  o.noiseSigma = 0;
  const double nominal = cv::mean(renderer->render(facingPose(0, 0, 0.3, 0, 0), o, 0).image)[0];
  o.exposureUs /= 2;
  const double half = cv::mean(renderer->render(facingPose(0, 0, 0.3, 0, 0), o, 0).image)[0];
  EXPECT_NEAR(half, nominal / 2, 1.0);
  o.exposureUs *= 2;
  o.brightness = 0.25;
  const double dim = cv::mean(renderer->render(facingPose(0, 0, 0.3, 0, 0), o, 0).image)[0];
  EXPECT_NEAR(dim, nominal / 4, 1.0);
}

TEST(SceneRendererTest, ScalesTheScenarioIntrinsicsToTheOutputSize) {
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 640, 360);
  ASSERT_TRUE(renderer.ok());
  const CameraIntrinsics expected = scenario.spec().camera.intrinsics.scaled(640, 360);
  EXPECT_EQ(renderer->intrinsics().width, 640);
  EXPECT_DOUBLE_EQ(renderer->intrinsics().fx, expected.fx);
  EXPECT_DOUBLE_EQ(renderer->intrinsics().cy, expected.cy);
  EXPECT_EQ(renderer->render(0, 0).image.size(), cv::Size(640, 360));
}

TEST(SceneRendererTest, RejectsUnknownDictionaryAndBadSize) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.marker.dictionary = "DICT_9X9_1";
  EXPECT_FALSE(SceneRenderer::create(*Scenario::fromSpec(spec), 640, 480).ok());
  spec = Scenario::builtIn().spec();
  spec.marker.id = 50;
  EXPECT_FALSE(SceneRenderer::create(*Scenario::fromSpec(spec), 640, 480).ok());
  EXPECT_FALSE(SceneRenderer::create(Scenario::builtIn(), 8, 8).ok());
}

TEST(SceneRendererTest, MarkerIsAbsentWhileOnTheRegistrationDevice) {
  const Scenario scenario = Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, 640, 360);
  ASSERT_TRUE(renderer.ok());
  const Phase* reg = scenario.findPhase("registration");
  ASSERT_NE(reg, nullptr);
  const RenderedFrame f = renderer->render(reg->mid(), 5);
  EXPECT_FALSE(f.markerDrawn);
  EXPECT_DOUBLE_EQ(f.occludedFraction, 1.0);
  EXPECT_FALSE(detect(f.image, "DICT_4X4_50", 7).found);
}

}  // namespace
}  // namespace paonav::tracker::sim

namespace paonav::tracker::sim {
namespace {

// A print error moves what the detector sees: the corners are drawn where the
// printed corners are, not where the host's model of the marker puts them.
TEST(SceneRendererTest, PrintedCornerErrorsMoveTheDetectedCorners) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.marker.printScale = 1.02;
  spec.marker.cornerErrorM = {Vec3(0.0004, 0, 0), Vec3(0, -0.0003, 0.0005), Vec3::Zero(), Vec3(-0.0002, 0.0002, -0.0004)};
  const Scenario printed = *Scenario::fromSpec(spec);
  const Scenario perfect = Scenario::builtIn();
  auto a = SceneRenderer::create(printed, 1280, 720);
  auto b = SceneRenderer::create(perfect, 1280, 720);
  ASSERT_TRUE(a.ok() && b.ok());
  const TimeNs t0 = perfect.trackingStart();
  const RenderedFrame fa = a->render(t0, 5), fb = b->render(t0, 5);
  const GroundTruth g = perfect.truth(t0);
  const auto nominal = markerCorners(spec.marker.sizeM);
  const Detection d = detect(fa.image, spec.marker.dictionary, spec.marker.id);
  ASSERT_TRUE(d.found);
  double moved = 0;
  for (size_t k = 0; k < 4; ++k) {
    // The frame reports the printed corner's projection, and the detector agrees.
    const Vec3 c = g.cameraMarker.apply(nominal[k] * spec.marker.printScale + spec.marker.cornerErrorM[k]);
    const Eigen::Vector2d expected = *a->intrinsics().project(c);
    EXPECT_LT((fa.corners[k] - expected).norm(), 1e-6);
    EXPECT_LT(std::hypot(d.corners[k].x - expected.x(), d.corners[k].y - expected.y()), 0.35) << k;
    moved = std::max(moved, (fa.corners[k] - fb.corners[k]).norm());
  }
  EXPECT_GT(moved, 1.0);  // a 2 % larger print at 16 cm: well over a pixel
}

// Rolling shutter: while the marker moves, each corner is seen when its row
// is exposed; held still, the frame equals the global-shutter one.
TEST(SceneRendererTest, RollingShutterShiftsCornersOnlyWhileMoving) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.lineTimeUs = 30.0;
  const Scenario rolling = *Scenario::fromSpec(spec);
  const Scenario global = Scenario::builtIn();
  auto a = SceneRenderer::create(rolling, 1280, 720);
  auto b = SceneRenderer::create(global, 1280, 720);
  ASSERT_TRUE(a.ok() && b.ok());
  const Phase* move = global.findPhase("reorient-move-2");
  const Phase* hold = global.findPhase("reorient-2");
  ASSERT_TRUE(move && hold);
  double movingShift = 0, stillShift = 0;
  const RenderedFrame ma = a->render(move->mid(), 1), mb = b->render(move->mid(), 1);
  const RenderedFrame ha = a->render(hold->mid(), 1), hb = b->render(hold->mid(), 1);
  for (size_t k = 0; k < 4; ++k) {
    movingShift = std::max(movingShift, (ma.corners[k] - mb.corners[k]).norm());
    stillShift = std::max(stillShift, (ha.corners[k] - hb.corners[k]).norm());
    // A corner's shift is the motion over its row's delay from the frame time.
    const double rowDelayS = 30e-6 * (mb.corners[k].y() - 360.0);
    const auto later = global.truth(move->mid() + secToNs(rowDelayS));
    const auto nominal = markerCorners(spec.marker.sizeM);
    const Eigen::Vector2d expected = *b->intrinsics().project(later.cameraMarker.apply(nominal[k]));
    EXPECT_LT((ma.corners[k] - expected).norm(), 0.05) << k;
  }
  EXPECT_GT(movingShift, 0.2);
  EXPECT_LT(stillShift, 1e-6);
}

// Motion blur: a moving marker's frame is the exposure's average, so it is
// smoother than the frozen frame; a still marker renders the same either way.
TEST(SceneRendererTest, MotionBlurSmearsOnlyAMovingMarker) {
  ScenarioSpec spec = Scenario::builtIn().spec();
  spec.camera.motionBlur = true;
  spec.camera.exposureUs = 16000;
  spec.motion.reorientMoveS = 0.3;  // a quick move: pixels of motion in one exposure
  spec.camera.pixelNoiseSigma = 0;
  ScenarioSpec sharpSpec = spec;
  sharpSpec.camera.motionBlur = false;
  auto a = SceneRenderer::create(*Scenario::fromSpec(spec), 640, 360);
  auto b = SceneRenderer::create(*Scenario::fromSpec(sharpSpec), 640, 360);
  ASSERT_TRUE(a.ok() && b.ok());
  const Scenario& sc = a->scenario();
  const Phase* move = sc.findPhase("reorient-move-2");
  const Phase* hold = sc.findPhase("reorient-2");
  const RenderedFrame ma = a->render(move->mid(), 3), mb = b->render(move->mid(), 3);
  std::vector<cv::Point> quad;
  for (const auto& c : mb.corners) quad.emplace_back(static_cast<int>(c.x()), static_cast<int>(c.y()));
  const cv::Rect box = cv::boundingRect(quad);
  auto sharpness = [&](const cv::Mat& m) {
    cv::Mat lap;
    cv::Laplacian(m(box), lap, CV_64F);
    return cv::norm(lap);
  };
  EXPECT_LT(sharpness(ma.image), 0.95 * sharpness(mb.image));
  const RenderedFrame ha = a->render(hold->mid(), 3), hb = b->render(hold->mid(), 3);
  EXPECT_EQ(cv::norm(ha.image, hb.image, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace paonav::tracker::sim
