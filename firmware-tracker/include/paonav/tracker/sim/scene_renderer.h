#pragma once
// Renders what the tracking unit's camera sees: the augmented marker's real
// ArUco pattern (OpenCV's predefined dictionary, white quiet zone, plastic
// rim) at a given pose T_C_A, over a textured static background (the camera
// is rigid to the pelvis, so the scene behind the marker does not move),
// through the scenario's pinhole + OpenCV distortion model, with optics blur,
// exposure/brightness, a glove-like occluder, sensor noise and blackouts.
//
// Pixel convention (OpenCV): the centre of pixel (0, 0) is at (0.0, 0.0), so
// the true corners from CameraIntrinsics::project compare directly with
// cv::aruco::detectMarkers + cornerSubPix.
//
// Speed: everything that does not depend on the pose is precomputed (the
// undistorted ray of every pixel, the blurred background, a texture pyramid
// of the marker, a bank of noise images); a frame costs one background copy,
// a remap of the marker's bounding box and a saturating noise add.
//
// Deterministic: the same (scenario seed, pose, options, frameIndex) gives
// the same image bit for bit, whatever was rendered before.
//
// Not thread-safe: render() reuses work buffers. Use one renderer per thread
// (construction costs ~50 ms at 1280x720; most of it is the ray table).

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "paonav/common/clock.h"
#include "paonav/common/geometry.h"
#include "paonav/common/result.h"
#include "paonav/common/scenario.h"

namespace paonav::tracker::sim {

// The side of the marker the occluder comes from, in the marker's own image
// (left = the -x_A edge, top = the +y_A edge).
enum class OcclusionSide { kLeft = 0, kTop = 1, kRight = 2, kBottom = 3 };

// Everything about one rendered frame that is not the pose.
struct RenderOptions {
  double noiseSigma = 2.0;        // additive sensor noise, gray levels, 1 sigma (0: none)
  double blurSigmaPx = 0.7;       // Gaussian optics/motion blur, pixels (0: none)
  double brightness = 1.0;        // scene illumination factor (1: nominal)
  double exposureUs = 8000.0;     // exposure time; relative to the nominal it scales the image
  double analogueGain = 2.0;      // sensor gain; relative to the nominal it scales the image
  double occludedFraction = 0.0;  // 0 visible, (0, 1) that fraction covered from `occlusionSide`, 1 hidden
  OcclusionSide occlusionSide = OcclusionSide::kLeft;
  bool markerPresent = true;      // false: the marker is elsewhere (transfer, registration)
  bool blackout = false;          // camera fault: an all-black frame
};

struct RenderedFrame {
  cv::Mat image;                  // CV_8UC1, continuous, width x height
  // True corners of the black square in distorted pixel coordinates, aruco
  // order TL, TR, BR, BL (project(T_C_A * markerCorners(side))).
  std::array<Eigen::Vector2d, 4> corners;
  bool cornersInFront = false;    // all four corners project (in front of the camera)
  bool cornersInImage = false;    // ... and lie inside the image
  bool markerDrawn = false;       // the marker pattern was rendered (maybe partly occluded)
  Pose cameraMarker;              // T_C_A used
  double occludedFraction = 0.0;  // 0..1, as rendered
  bool blackout = false;
  double exposureUs = 0.0;
  double analogueGain = 1.0;
  double digitalGain = 1.0;
  TimeNs scenarioTime = 0;        // 0 for pose renders
  uint64_t frameIndex = 0;
};

// Maps an OpenCV predefined dictionary name ("DICT_4X4_50", ...) to its enum value.
Result<int> arucoDictionaryId(const std::string& name);

class SceneRenderer {
 public:
  // Renders at width x height: the scenario's intrinsics are scaled with
  // CameraIntrinsics::scaled. Fails on an unknown dictionary or marker id, or
  // a size outside 16..8192.
  static Result<SceneRenderer> create(const Scenario& scenario, int width, int height);

  // The scaled intrinsics the image is rendered with.
  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  cv::Size size() const { return {intrinsics_.width, intrinsics_.height}; }
  const Scenario& scenario() const { return scenario_; }
  // The scenario's camera model as render options (noise, blur, exposure, gain).
  RenderOptions nominalOptions() const;

  // The scene at scenario time t (ns): the true pose T_C_A(t), the scenario's
  // occlusions (marker absent during transfer/registration) and blackout
  // faults, and its camera and print errors: the marker drawn through its
  // printed corners (print scale, corner and flatness error), each corner at
  // the time its row is exposed (rolling shutter), and the image averaged
  // over the exposure while the marker moves (motion blur).
  RenderedFrame render(TimeNs scenarioTime, uint64_t frameIndex);
  // Any pose T_C_A with explicit options; frameIndex picks the noise.
  RenderedFrame render(const Pose& cameraMarker, const RenderOptions& options, uint64_t frameIndex);

 private:
  struct TextureLevel {
    cv::Mat premultiplied;  // CV_8UC2: gray * alpha / 255, alpha
    double markerSideTexels = 0;
    double texelM = 0;      // texel size in the marker plane, metres
  };

  SceneRenderer() = default;
  void buildRays();
  void buildBackground();
  Status buildTextures();
  void buildNoiseBank(double sigma);
  const TextureLevel& levelFor(double markerSidePx) const;
  // Where the marker is drawn: the pose (for the occluder) and the
  // homography from the texture's marker plane (a, b) to normalised rays,
  // x ~ planeToRays (a, b, 1), that puts the black square's corners where
  // they are in the camera.
  struct Placement {
    Pose cameraMarker;
    Mat3 planeToRays = Mat3::Identity();
    std::array<Vec3, 4> cornersC;  // the black square's corners in C, metres
  };
  Placement placementOf(const Pose& cameraMarker) const;
  // The scenario's marker at t: printed corners, each at its row's time.
  Placement placementAt(TimeNs t) const;
  RenderedFrame renderPlaced(const Placement& placement, const RenderOptions& options, uint64_t frameIndex);
  // Composites the marker into scratch_ inside `box`; returns false if nothing was drawn.
  void drawMarker(const Mat3& planeToRays, const cv::Rect& box, const TextureLevel& level);
  // Fills the occluder polygon into scratch_; returns its image polygon's bounds.
  std::vector<cv::Point> occluderPolygon(const Pose& cameraMarker, double fraction,
                                         OcclusionSide side) const;
  void addNoise(cv::Mat& image, double sigma, uint64_t frameIndex);

  Scenario scenario_ = Scenario::builtIn();
  CameraIntrinsics intrinsics_;
  double nominalExposureUs_ = 8000.0;
  double nominalGain_ = 2.0;
  double markerSideM_ = 0.035;
  double textureHalfExtentM_ = 0;     // half the side of the whole texture (marker + quiet zone + rim)
  cv::Mat rayX_, rayY_;               // CV_32F: undistorted normalised coordinates of each pixel
  cv::Mat background_;                // CV_8U, sharp
  cv::Mat blurredBackground_;         // CV_8U, blurred with blurredSigma_
  double blurredSigma_ = -1;
  cv::Mat scratch_;                   // background_ with this frame's marker/occluder drawn in
  std::vector<TextureLevel> levels_;  // increasing resolution
  std::vector<cv::Mat> noisePos_, noiseNeg_;  // noise bank, split in saturating add/subtract parts
  double noiseSigma_ = -1;
  cv::Mat mapX_, mapY_, patch_;       // per-frame work buffers
};

}  // namespace paonav::tracker::sim
