#include "detection_frames.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "paonav/common/rotation.h"
#include "paonav/common/scenario.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace paonav::bench {
namespace {

// Views of the fragment during reorientation: the marker faces the camera
// (rotX(pi)) tilted up to 25 degrees about each axis, turned about its
// normal, and off the optical axis by up to 12 % of the distance.
struct View {
  double tiltXDeg, tiltYDeg, spinDeg, offsetX, offsetY;
};
constexpr View kViews[] = {
    {0, 0, 0, 0, 0},          {18, 0, 10, 0.08, 0},      {-15, 12, -20, -0.06, 0.04},
    {0, -22, 35, 0.04, -0.06}, {25, 8, 60, -0.10, 0.05}, {-8, -25, -45, 0.12, 0.02},
    {12, 20, 90, 0.0, -0.08},  {-22, -10, 150, -0.04, -0.03},
};

}  // namespace

double quadSidePx(const host::MarkerCornersPx& c) {
  double s = 0.0;
  for (size_t i = 0; i < 4; ++i) s += (c[(i + 1) % 4] - c[i]).norm();
  return s / 4.0;
}

const FrameSet& detectionFrames(int width, int height, double distanceM) {
  static std::map<std::tuple<int, int, int>, FrameSet> cache;
  const auto key = std::make_tuple(width, height, static_cast<int>(std::lround(distanceM * 100)));
  if (auto it = cache.find(key); it != cache.end()) return it->second;

  const Scenario sc = Scenario::builtIn();
  auto renderer = tracker::sim::SceneRenderer::create(sc, width, height).value();
  FrameSet set;
  set.width = width;
  set.height = height;
  set.distanceM = distanceM;
  set.name = sizeName(width, height) + "/" + std::to_string(std::get<2>(key)) + "cm";
  set.intrinsics = renderer.intrinsics();
  set.markerSizeM = sc.spec().marker.sizeM;
  set.dictionary = sc.spec().marker.dictionary;
  set.markerId = sc.spec().marker.id;
  set.minSidePx = 1e9;
  const tracker::sim::RenderOptions options = renderer.nominalOptions();
  uint64_t k = 0;
  for (const View& v : kViews) {
    Pose T;
    T.q = Quat(rotX(kPi)) * Quat(rotX(deg2rad(v.tiltXDeg))) * Quat(rotY(deg2rad(v.tiltYDeg))) *
          Quat(rotZ(deg2rad(v.spinDeg)));
    T.q.normalize();
    T.t = Vec3(v.offsetX * distanceM, v.offsetY * distanceM, distanceM);
    tracker::sim::RenderedFrame f = renderer.render(T, options, k++);
    if (!f.cornersInImage) continue;
    DetectionFrame d;
    d.image = f.image.clone();
    d.cameraMarker = T;
    const double shift = 0.004 * width;
    for (size_t i = 0; i < 4; ++i) {
      d.truth[i] = f.corners[i];
      d.predicted[i] = f.corners[i] + Eigen::Vector2d(shift, -0.6 * shift);
    }
    const double side = quadSidePx(d.truth);
    set.minSidePx = std::min(set.minSidePx, side);
    set.maxSidePx = std::max(set.maxSidePx, side);
    set.frames.push_back(std::move(d));
  }
  return cache.emplace(key, std::move(set)).first->second;
}

}  // namespace paonav::bench
