#pragma once
// The rendered frames every detector is measured on: the built-in scenario's
// camera (pinhole + distortion, optics blur, sensor noise) at 640x480,
// 1280x720 or 1920x1080, with its 35 mm marker at 15, 30 or 50 cm, tilted
// and shifted over a fixed set of views, each with its true corners. The same
// (size, distance) always gives the same frames, whichever detector asks.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "paonav/common/geometry.h"
#include "paonav/host/detection/marker_detector.h"
#include "bench_support.h"

namespace paonav::bench {

struct DetectionFrame {
  cv::Mat image;                       // CV_8UC1
  host::MarkerCornersPx truth;         // true corners, aruco order
  // The truth shifted as the tracking prediction (IMU orientation, last
  // position) leaves it at 60 fps: 0.4 % of the width right, 0.24 % up
  // (~5 px at 1280x720).
  host::MarkerCornersPx predicted;
  Pose cameraMarker;                   // T_C_A rendered
};

struct FrameSet {
  int width = 0, height = 0;
  double distanceM = 0.0;
  std::string name;                    // "1280x720/30cm"
  CameraIntrinsics intrinsics;         // the renderer's, at this size
  double markerSizeM = 0.0;
  std::string dictionary;
  int markerId = 0;
  std::vector<DetectionFrame> frames;
  double minSidePx = 0.0, maxSidePx = 0.0;  // marker side over the set
};

// Rendered on first use and kept (a few ms per frame).
const FrameSet& detectionFrames(int width, int height, double distanceM);

// The sizes and distances of the issue: every detector runs on all of them.
struct SizeCase {
  int width, height;
};
inline constexpr SizeCase kSizes[] = {{640, 480}, {1280, 720}, {1920, 1080}};
inline constexpr double kDistancesM[] = {0.15, 0.30, 0.50};

// Mean side of a corner quad, px.
double quadSidePx(const host::MarkerCornersPx& c);

}  // namespace paonav::bench
