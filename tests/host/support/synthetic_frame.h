#pragma once
// A small marker renderer for the host tests and the detection benchmark:
// the ArUco marker (with a white quiet zone) mapped by the exact plane
// homography of T_C_A into a pinhole camera without distortion, on a
// textured background, then blurred and noised. Returns the true corners.
// (The tracker's scene renderer is the full simulator; this one only needs
// OpenCV and keeps the host tests independent of the tracker branch.)

#include <array>
#include <cmath>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "paonav/common/geometry.h"

namespace paonav::host::testing {

struct RenderOptions {
  std::string dictionary = "DICT_4X4_50";
  int markerId = 7;
  double markerSizeM = 0.035;
  double quietZone = 0.25;        // white margin around the black square, fraction of its side
  double noiseSigma = 2.0;        // gray levels
  double blurSigmaPx = 0.7;
  double paperGray = 235.0, inkGray = 25.0;
  double occludeFraction = 0.0;   // covers this fraction of the marker from its left edge
  uint64_t seed = 1;
  bool clutter = true;            // dark/light rectangles and a gradient in the background
};

struct RenderedFrame {
  cv::Mat gray;                               // CV_8UC1
  std::array<Eigen::Vector2d, 4> corners{};   // true corners, aruco order
  bool visible = false;                       // all four corners in the image
};

inline cv::Ptr<cv::aruco::Dictionary> testDictionary(const std::string& name) {
  static const std::pair<const char*, int> table[] = {{"DICT_4X4_50", cv::aruco::DICT_4X4_50},
                                                      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
                                                      {"DICT_6X6_250", cv::aruco::DICT_6X6_250}};
  for (auto& [n, id] : table)
    if (name == n) return cv::aruco::getPredefinedDictionary(id);
  return cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
}

inline cv::Mat background(int width, int height, uint64_t seed, bool clutter) {
  cv::Mat bg(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y) {
    uint8_t* row = bg.ptr<uint8_t>(y);
    for (int x = 0; x < width; ++x) row[x] = static_cast<uint8_t>(90 + 50.0 * x / width + 20.0 * y / height);
  }
  if (clutter) {
    cv::RNG rng(seed * 7919 + 3);
    for (int i = 0; i < 12; ++i) {
      const int w = rng.uniform(width / 20, width / 6), h = rng.uniform(height / 20, height / 6);
      const cv::Rect r(rng.uniform(0, width - w), rng.uniform(0, height - h), w, h);
      cv::rectangle(bg, r, cv::Scalar(rng.uniform(0, 2) ? rng.uniform(20, 60) : rng.uniform(180, 240)), cv::FILLED);
    }
  }
  return bg;
}

inline RenderedFrame renderMarker(const CameraIntrinsics& k, const Pose& cameraMarker, const RenderOptions& o = {}) {
  RenderedFrame f;
  const auto obj = markerCorners(o.markerSizeM);
  for (size_t i = 0; i < 4; ++i) {
    auto p = k.project(cameraMarker.apply(obj[i]));
    if (!p) return f;
    f.corners[i] = *p;
  }
  f.visible = true;
  for (const auto& c : f.corners) f.visible = f.visible && k.inImage(c, 1.0);

  // Marker image: black square of N px with a white quiet zone.
  const auto dict = testDictionary(o.dictionary);
  const int cells = dict->markerSize + 2;
  const int N = cells * 40;
  cv::Mat code;
  cv::aruco::drawMarker(dict, o.markerId, N, code, 1);
  const int q = static_cast<int>(std::lround(o.quietZone * N));
  cv::Mat canvas(N + 2 * q, N + 2 * q, CV_8UC1, cv::Scalar(255));
  code.copyTo(canvas(cv::Rect(q, q, N, N)));
  canvas.convertTo(canvas, CV_8UC1, (o.paperGray - o.inkGray) / 255.0, o.inkGray);
  if (o.occludeFraction > 0.0) {
    const int w = static_cast<int>(std::lround(o.occludeFraction * (N + 2 * q)));
    canvas(cv::Rect(0, 0, std::min(w, canvas.cols), canvas.rows)).setTo(cv::Scalar(120));
  }

  // Continuous canvas coordinates of the black square's corners (pixel
  // centres at integers, so the square spans [q - 0.5, q + N - 0.5]).
  const float a = static_cast<float>(q) - 0.5f, b = static_cast<float>(q + N) - 0.5f;
  const cv::Point2f src[4] = {{a, a}, {b, a}, {b, b}, {a, b}};
  cv::Point2f dst[4];
  for (size_t i = 0; i < 4; ++i)
    dst[i] = cv::Point2f(static_cast<float>(f.corners[i].x()), static_cast<float>(f.corners[i].y()));
  const cv::Mat H = cv::getPerspectiveTransform(src, dst);

  cv::Mat img = background(k.width, k.height, o.seed, o.clutter);
  // Supersampled warp for anti-aliasing: warp at 2x, then area-downsample.
  cv::Mat S = (cv::Mat_<double>(3, 3) << 2, 0, 0.5, 0, 2, 0.5, 0, 0, 1);
  cv::Mat big;
  cv::resize(img, big, cv::Size(), 2.0, 2.0, cv::INTER_NEAREST);
  cv::warpPerspective(canvas, big, S * H, big.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
  cv::resize(big, img, img.size(), 0, 0, cv::INTER_AREA);
  if (o.blurSigmaPx > 0.0) cv::GaussianBlur(img, img, cv::Size(0, 0), o.blurSigmaPx);
  if (o.noiseSigma > 0.0) {
    cv::Mat noise(img.size(), CV_16SC1);
    cv::RNG rng(o.seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, o.noiseSigma);
    cv::Mat sum;
    img.convertTo(sum, CV_16SC1);
    sum += noise;
    sum.convertTo(img, CV_8UC1);
  }
  f.gray = img;
  return f;
}

// A marker facing the camera at distance z (m), tilted by tiltDeg about an
// in-plane axis at axisAngleDeg from the marker's x, offset (x, y) m.
inline Pose facingPose(double z, double tiltDeg, double axisAngleDeg = 30.0, double x = 0.0, double y = 0.0,
                       double spinDeg = 0.0) {
  const Quat facing(rotX(kPi));  // marker z towards the camera
  const double ax = deg2rad(axisAngleDeg);
  const Vec3 axis(std::cos(ax), std::sin(ax), 0.0);
  const Quat q = facing * expQuat(Vec3::UnitZ() * deg2rad(spinDeg)) * expQuat(axis * deg2rad(tiltDeg));
  return {q.normalized(), Vec3(x, y, z)};
}

}  // namespace paonav::host::testing
