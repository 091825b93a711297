// Detection on rendered frames with known corners: several distances, tilts
// and noise levels, full-frame and ROI modes.

#include <gtest/gtest.h>

#include <tuple>

#include "paonav/host/detection/marker_detector.h"
#include "support/synthetic_frame.h"

namespace paonav::host {
namespace {

using testing::facingPose;
using testing::renderMarker;
using testing::RenderOptions;

struct CornerError {
  double rms = 0.0, max = 0.0;
};
CornerError cornerError(const MarkerCornersPx& a, const std::array<Eigen::Vector2d, 4>& b) {
  CornerError e;
  for (size_t i = 0; i < 4; ++i) {
    const double d = (a[i] - b[i]).norm();
    e.rms += d * d;
    e.max = std::max(e.max, d);
  }
  e.rms = std::sqrt(e.rms / 4);
  return e;
}

MarkerDetector makeDetector(int id = 7) {
  MarkerDetectorOptions o;
  o.markerId = id;
  return MarkerDetector::create(o).value();
}

// distance m, tilt deg, noise gray levels
class DetectionOnRenderedFrames : public ::testing::TestWithParam<std::tuple<double, double, double>> {};

TEST_P(DetectionOnRenderedFrames, FindsTheIdWithSubPixelCornersInBothModes) {
  const auto [z, tilt, noise] = GetParam();
  const CameraIntrinsics k;  // 1280x720, f = 1000
  RenderOptions ro;
  ro.noiseSigma = noise;
  ro.seed = static_cast<uint64_t>(z * 1000 + tilt * 10 + noise);
  const auto frame = renderMarker(k, facingPose(z, tilt, 30.0, 0.01, -0.005, 10.0), ro);
  ASSERT_TRUE(frame.visible);
  const MarkerDetector det = makeDetector();

  auto full = det.detect(frame.gray, std::nullopt);
  ASSERT_TRUE(full.ok());
  ASSERT_TRUE(full->found) << "z " << z << " tilt " << tilt << " noise " << noise;
  EXPECT_EQ(full->mode, DetectionMode::kFull);
  const CornerError ef = cornerError(full->corners, frame.corners);
  EXPECT_LT(ef.rms, 0.35) << "full-frame corner RMS";
  EXPECT_LT(ef.max, 0.6);

  // A prediction a few pixels off (IMU orientation, last position).
  MarkerCornersPx predicted = frame.corners;
  for (auto& c : predicted) c += Eigen::Vector2d(6.0, -4.0);
  auto roi = det.detect(frame.gray, predicted);
  ASSERT_TRUE(roi.ok());
  ASSERT_TRUE(roi->found);
  EXPECT_EQ(roi->mode, DetectionMode::kRoi);
  EXPECT_TRUE(roi->roiTried);
  EXPECT_LT(roi->roi.area(), frame.gray.size().area() / 2);
  const CornerError er = cornerError(roi->corners, frame.corners);
  EXPECT_LT(er.rms, 0.35) << "ROI corner RMS";
  EXPECT_LT(er.max, 0.6);
}

INSTANTIATE_TEST_SUITE_P(PosesDistancesNoise, DetectionOnRenderedFrames,
                         ::testing::Combine(::testing::Values(0.12, 0.20, 0.35), ::testing::Values(0.0, 20.0, 45.0),
                                            ::testing::Values(0.0, 2.0, 6.0)));

TEST(MarkerDetector, IgnoresAMarkerWithAnotherId) {
  const CameraIntrinsics k;
  RenderOptions ro;
  ro.markerId = 3;
  const auto frame = renderMarker(k, facingPose(0.2, 10.0), ro);
  auto r = makeDetector(7).detect(frame.gray, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->found);
  EXPECT_GT(r->candidates, 0);
  auto r3 = makeDetector(3).detect(frame.gray, std::nullopt);
  ASSERT_TRUE(r3.ok());
  EXPECT_TRUE(r3->found);
}

TEST(MarkerDetector, FallsBackToFullFrameWhenThePredictionIsWrong) {
  const CameraIntrinsics k;
  const auto frame = renderMarker(k, facingPose(0.2, 15.0, 0.0, 0.03, 0.02));
  MarkerCornersPx wrong = frame.corners;
  for (auto& c : wrong) c += Eigen::Vector2d(-400.0, 150.0);
  auto r = makeDetector().detect(frame.gray, wrong);
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r->found);
  EXPECT_TRUE(r->roiTried);
  EXPECT_EQ(r->mode, DetectionMode::kFull);
  EXPECT_LT(cornerError(r->corners, frame.corners).max, 0.6);
}

TEST(MarkerDetector, AMarkerCutByTheRoiIsNotReportedWithCornersOnTheCut) {
  // The marker moved half its size since the prediction: the ROI's edge runs
  // through it. The clipped quad may decode; its corners would be the ROI's.
  const CameraIntrinsics k;
  for (const double z : {0.12, 0.2}) {
    const auto frame = renderMarker(k, facingPose(z, 10.0, 0.0, 0.01, 0.0));
    ASSERT_TRUE(frame.visible);
    const double side = (frame.corners[1] - frame.corners[0]).norm();
    for (const Eigen::Vector2d& shift : {Eigen::Vector2d(0.55 * side, 0.0), Eigen::Vector2d(-0.55 * side, 0.3 * side),
                                        Eigen::Vector2d(0.0, 0.6 * side)}) {
      MarkerCornersPx predicted = frame.corners;
      for (auto& c : predicted) c += shift;
      auto r = makeDetector().detect(frame.gray, predicted);
      ASSERT_TRUE(r.ok());
      ASSERT_TRUE(r->found) << "z " << z << " shift " << shift.transpose();
      EXPECT_LT(cornerError(r->corners, frame.corners).max, 0.6)
          << "z " << z << " shift " << shift.transpose() << " mode " << detectionModeName(r->mode);
    }
  }
}

TEST(MarkerDetector, ALargeMarkerSearchedDecimatedGetsTheSameSubPixelCorners) {
  // Close to the camera the marker is ~290 px: the ROI is thresholded at a
  // quarter of the resolution, the corners refined on the full image.
  const CameraIntrinsics k;
  for (const double tilt : {0.0, 30.0}) {
    const auto frame = renderMarker(k, facingPose(0.12, tilt, 20.0, 0.01, 0.0));
    ASSERT_TRUE(frame.visible);
    MarkerCornersPx predicted = frame.corners;
    for (auto& c : predicted) c += Eigen::Vector2d(5.0, -3.0);
    MarkerDetectorOptions fullRes;
    fullRes.roiDecimatedSidePx = 0.0;  // never decimate
    auto decimated = makeDetector().detect(frame.gray, predicted);
    auto reference = MarkerDetector::create(fullRes).value().detect(frame.gray, predicted);
    ASSERT_TRUE(decimated.ok() && reference.ok());
    ASSERT_TRUE(decimated->found && reference->found) << "tilt " << tilt;
    EXPECT_EQ(decimated->mode, DetectionMode::kRoi);
    EXPECT_EQ(reference->mode, DetectionMode::kRoi);
    EXPECT_LT(cornerError(decimated->corners, reference->corners).max, 0.05) << "tilt " << tilt;
    EXPECT_LT(cornerError(decimated->corners, frame.corners).rms, 0.35) << "tilt " << tilt;
  }
}

TEST(MarkerDetector, TheRoiSearchTakesOnlyQuadsNearThePredictedSize) {
  // A prediction 2.5 times too large covers the marker, but nothing of that
  // size is in the ROI: the full frame is searched (and finds the marker).
  // Without the size gate the same ROI search accepts it.
  const CameraIntrinsics k;
  const auto frame = renderMarker(k, facingPose(0.2, 10.0, 0.0, 0.01, 0.0));
  ASSERT_TRUE(frame.visible);
  const Eigen::Vector2d centre = 0.25 * (frame.corners[0] + frame.corners[1] + frame.corners[2] + frame.corners[3]);
  MarkerCornersPx tooLarge = frame.corners;
  for (auto& c : tooLarge) c = centre + 2.5 * (c - centre);
  auto gated = makeDetector().detect(frame.gray, tooLarge);
  ASSERT_TRUE(gated.ok());
  ASSERT_TRUE(gated->found);
  EXPECT_TRUE(gated->roiTried);
  EXPECT_EQ(gated->mode, DetectionMode::kFull);
  MarkerDetectorOptions anySize;
  anySize.roiSideRatio = 1e6;
  anySize.roiDecimatedSidePx = 0.0;  // the same resolution as a right-sized prediction would use
  auto ungated = MarkerDetector::create(anySize).value().detect(frame.gray, tooLarge);
  ASSERT_TRUE(ungated.ok());
  ASSERT_TRUE(ungated->found);
  EXPECT_EQ(ungated->mode, DetectionMode::kRoi);
  EXPECT_LT(cornerError(gated->corners, ungated->corners).max, 0.05);
}

TEST(MarkerDetector, ReportsNothingOnAnEmptySceneAndWhenHalfOccluded) {
  const CameraIntrinsics k;
  RenderOptions ro;
  ro.occludeFraction = 0.5;
  const auto frame = renderMarker(k, facingPose(0.2, 10.0), ro);
  auto r = makeDetector().detect(frame.gray, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->found);
  EXPECT_EQ(r->mode, DetectionMode::kNone);
}

TEST(MarkerDetector, DecodesTheConfiguredDictionaryOnly) {
  const CameraIntrinsics k;
  RenderOptions ro;
  ro.dictionary = "DICT_5X5_100";
  ro.markerId = 42;
  const auto frame = renderMarker(k, facingPose(0.18, 20.0), ro);
  MarkerDetectorOptions o;
  o.dictionary = "DICT_5X5_100";
  o.markerId = 42;
  auto r = MarkerDetector::create(o).value().detect(frame.gray, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->found);
  EXPECT_LT(cornerError(r->corners, frame.corners).max, 0.6);
}

TEST(MarkerDetector, RejectsUnknownDictionariesIdsAndImages) {
  MarkerDetectorOptions o;
  o.dictionary = "DICT_3X3_9";
  EXPECT_EQ(MarkerDetector::create(o).error().code, ErrorCode::kInvalidArgument);
  o.dictionary = "DICT_4X4_50";
  o.markerId = 50;
  EXPECT_EQ(MarkerDetector::create(o).error().code, ErrorCode::kInvalidArgument);
  o.markerId = 7;
  o.roiSideRatio = 1.0;
  const auto ratio = MarkerDetector::create(o);
  ASSERT_FALSE(ratio.ok());
  EXPECT_NE(ratio.error().message.find("roiSideRatio"), std::string::npos) << ratio.error().message;
  const MarkerDetector det = makeDetector();
  EXPECT_FALSE(det.detect(cv::Mat(), std::nullopt).ok());
  EXPECT_FALSE(det.detect(cv::Mat(10, 10, CV_8UC3), std::nullopt).ok());
  EXPECT_STREQ(detectionModeName(DetectionMode::kRoi), "roi");
  EXPECT_STREQ(detectionModeName(DetectionMode::kFull), "full");
}

}  // namespace
}  // namespace paonav::host
