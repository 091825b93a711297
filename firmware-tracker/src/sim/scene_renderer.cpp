#include "paonav/tracker/sim/scene_renderer.h"

#include "paonav/common/aruco_dictionary.h"

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "paonav/common/noise.h"

namespace paonav::tracker::sim {
namespace {

// Marker print layout, relative to the black square's side s: a white quiet
// zone (detectors need it) and the housing's rim around the paper.
constexpr double kQuietZone = 0.25;
constexpr double kRim = 0.12;
constexpr double kRimGray = 95.0;
// The texture's finest level has about this many texels across the black square.
constexpr int kMasterSideTexels = 720;
constexpr double kLevelStep = 1.2599210498948732;  // 2^(1/3)
constexpr double kCoarsestSideTexels = 12.0;
// Texels per image pixel the level is chosen for. Two: the bilinear kernel
// then adds little blur beyond the optics' own (a detector's sub-pixel corner
// bias grows with blur), while the area-averaged level still anti-aliases.
constexpr double kTexelsPerPixel = 1.0;
// Glove (latex) gray level and the amplitude of its fingers' outline, in s.
constexpr double kGloveGray = 178.0;
constexpr double kGloveWiggle = 0.05;
// Noise bank: images a little larger than the frame, picked and offset per frame.
constexpr int kNoiseBankSize = 6;
constexpr int kNoisePad = 48;
// Noise streams private to the renderer (the shared ones are in noise.h).
constexpr uint64_t kStreamOcclusionSide = 12;
constexpr uint64_t kStreamGlove = 13;


// Inverse of the OpenCV distortion model by fixed-point iteration (as
// cv::undistortPoints does), with enough iterations for the residual to be
// far below a pixel for any lens a scenario would describe.
Eigen::Vector2d undistortNormalised(const CameraIntrinsics& k, double u, double v) {
  const double xd = (u - k.cx) / k.fx;
  const double yd = (v - k.cy) / k.fy;
  const auto [k1, k2, p1, p2, k3] = k.dist;
  double x = xd, y = yd;
  for (int i = 0; i < 30; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    const double dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    if (std::abs(radial) < 1e-9) break;
    x = (xd - dx) / radial;
    y = (yd - dy) / radial;
  }
  return {x, y};
}

cv::Rect clipRect(const cv::Rect& r, const cv::Size& size) { return r & cv::Rect(0, 0, size.width, size.height); }

// Projects a marker-plane point (a, b) to distorted pixels through the
// plane-to-ray homography.
std::optional<Eigen::Vector2d> projectPlane(const CameraIntrinsics& k, const Mat3& planeToRays, double a, double b) {
  return k.project(planeToRays * Vec3(a, b, 1.0));
}

// The homography taking the four plane points to the four rays (direct
// linear transform, exact for four points in general position), scaled so
// that the centre maps in front of the camera.
Mat3 homographyFromCorners(const std::array<Eigen::Vector2d, 4>& plane, const std::array<Vec3, 4>& raysC) {
  Eigen::Matrix<double, 8, 9> a = Eigen::Matrix<double, 8, 9>::Zero();
  for (int i = 0; i < 4; ++i) {
    const double x = plane[i].x(), y = plane[i].y();
    const double u = raysC[i].x() / raysC[i].z(), v = raysC[i].y() / raysC[i].z();
    a.row(2 * i) << x, y, 1, 0, 0, 0, -u * x, -u * y, -u;
    a.row(2 * i + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y, -v;
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 8, 9>> svd(a, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> h = svd.matrixV().col(8);
  Mat3 m;
  m << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  if (m(2, 2) < 0) m = -m;
  return m;
}

}  // namespace

// The shared name table (common/aruco_dictionary.h) follows OpenCV's enum.
static_assert(cv::aruco::DICT_4X4_50 == 0 && cv::aruco::DICT_7X7_1000 == 15 &&
              cv::aruco::DICT_ARUCO_ORIGINAL == 16 && cv::aruco::DICT_APRILTAG_36h11 == 20);

Result<int> arucoDictionaryId(const std::string& name) { return paonav::arucoDictionaryId(name); }

Result<SceneRenderer> SceneRenderer::create(const Scenario& scenario, int width, int height) {
  if (width < 16 || height < 16 || width > 8192 || height > 8192)
    return Error(ErrorCode::kOutOfRange,
                 "render size " + std::to_string(width) + "x" + std::to_string(height) + " is outside 16..8192");
  SceneRenderer r;
  r.scenario_ = scenario;
  const CameraSimModel& cam = scenario.spec().camera;
  r.intrinsics_ = cam.intrinsics.scaled(width, height);
  r.nominalExposureUs_ = cam.exposureUs;
  r.nominalGain_ = cam.analogueGain;
  r.markerSideM_ = scenario.spec().marker.sizeM;
  if (!(r.markerSideM_ > 0)) return Error(ErrorCode::kInvalidArgument, "marker size must be positive");
  PAONAV_TRY(r.buildTextures());
  r.buildRays();
  r.buildBackground();
  return r;
}

RenderOptions SceneRenderer::nominalOptions() const {
  const CameraSimModel& cam = scenario_.spec().camera;
  RenderOptions o;
  // The scenario's noise and blur are given at its native resolution; blur
  // in pixels scales with the image, noise per pixel does not.
  const double scale = static_cast<double>(intrinsics_.width) / cam.intrinsics.width;
  o.noiseSigma = cam.pixelNoiseSigma;
  o.blurSigmaPx = cam.blurSigmaPx * scale;
  o.brightness = cam.brightness;
  o.exposureUs = cam.exposureUs;
  o.analogueGain = cam.analogueGain;
  return o;
}

void SceneRenderer::buildRays() {
  const int w = intrinsics_.width, h = intrinsics_.height;
  rayX_.create(h, w, CV_32F);
  rayY_.create(h, w, CV_32F);
  const bool distorted = std::any_of(intrinsics_.dist.begin(), intrinsics_.dist.end(),
                                     [](double d) { return d != 0.0; });
  for (int v = 0; v < h; ++v) {
    auto* rx = rayX_.ptr<float>(v);
    auto* ry = rayY_.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      if (distorted) {
        const Eigen::Vector2d n = undistortNormalised(intrinsics_, u, v);
        rx[u] = static_cast<float>(n.x());
        ry[u] = static_cast<float>(n.y());
      } else {
        rx[u] = static_cast<float>((u - intrinsics_.cx) / intrinsics_.fx);
        ry[u] = static_cast<float>((v - intrinsics_.cy) / intrinsics_.fy);
      }
    }
  }
}

void SceneRenderer::buildBackground() {
  // Drapes and tissue: smooth noise in a few octaves, a soft lighting falloff
  // and a few long strokes (instrument edges, drape folds). Static, seeded.
  const int w = intrinsics_.width, h = intrinsics_.height;
  const uint64_t seed = scenario_.spec().seed;
  cv::RNG rng(hashKey(seed, kStreamCameraBackground, 0));
  cv::Mat acc(h, w, CV_32F, cv::Scalar(112.0));
  const double scale = w / 1280.0;
  const struct { double cellPx, amplitude; } octaves[] = {{220, 26}, {70, 14}, {22, 8}, {6, 4}};
  for (const auto& o : octaves) {
    const int cell = std::max(2, static_cast<int>(o.cellPx * scale));
    cv::Mat coarse(h / cell + 2, w / cell + 2, CV_32F);
    rng.fill(coarse, cv::RNG::NORMAL, 0.0, o.amplitude);
    cv::Mat fine;
    cv::resize(coarse, fine, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
    acc += fine;
  }
  for (int v = 0; v < h; ++v) {
    const float falloff = static_cast<float>(18.0 * (1.0 - 2.0 * v / h));
    auto* row = acc.ptr<float>(v);
    for (int u = 0; u < w; ++u) row[u] += falloff;
  }
  acc.convertTo(background_, CV_8U);
  for (int i = 0; i < 4; ++i) {
    const cv::Point a(rng.uniform(0, w), rng.uniform(0, h));
    const cv::Point b(rng.uniform(0, w), rng.uniform(0, h));
    const int gray = rng.uniform(40, 200);
    cv::line(background_, a, b, cv::Scalar(gray), std::max(1, static_cast<int>(rng.uniform(2, 9) * scale)),
             cv::LINE_AA);
  }
  scratch_ = background_.clone();
  blurredSigma_ = -1;
}

Status SceneRenderer::buildTextures() {
  const MarkerSpec& m = scenario_.spec().marker;
  PAONAV_ASSIGN_OR_RETURN(const int dictId, arucoDictionaryId(m.dictionary));
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(dictId);
  if (m.id < 0 || m.id >= dict->bytesList.rows)
    return Error(ErrorCode::kOutOfRange, "marker id " + std::to_string(m.id) + " is not in " + m.dictionary +
                                             " (" + std::to_string(dict->bytesList.rows) + " markers)");
  // The master: an integer number of texels per marker cell so drawMarker
  // does not resample, and integer quiet zone and rim.
  const int cells = dict->markerSize + 2;
  const int side = cells * std::max(1, kMasterSideTexels / cells);
  const int quiet = static_cast<int>(std::lround(kQuietZone * side));
  const int rim = static_cast<int>(std::lround(kRim * side));
  const int total = side + 2 * (quiet + rim);
  cv::Mat pattern;
  dict->drawMarker(m.id, side, pattern, 1);
  const CameraSimModel& cam = scenario_.spec().camera;
  const auto ink = static_cast<uchar>(std::clamp(cam.inkGray, 0.0, 255.0));
  const auto paper = static_cast<uchar>(std::clamp(cam.paperGray, 0.0, 255.0));
  cv::Mat master(total, total, CV_8U, cv::Scalar(kRimGray));
  master(cv::Rect(rim, rim, side + 2 * quiet, side + 2 * quiet)).setTo(paper);
  cv::Mat square = master(cv::Rect(rim + quiet, rim + quiet, side, side));
  for (int v = 0; v < side; ++v)
    for (int u = 0; u < side; ++u) square.at<uchar>(v, u) = pattern.at<uchar>(v, u) ? paper : ink;

  const double masterTexelM = markerSideM_ / side;
  textureHalfExtentM_ = 0.5 * total * masterTexelM;
  const double extentM = total * masterTexelM;
  levels_.clear();
  for (double s = kCoarsestSideTexels;; s *= kLevelStep) {
    const bool last = s * kLevelStep > side;
    const int n = last ? total : std::max(2, static_cast<int>(std::lround(total * s / side)));
    cv::Mat gray;
    if (last)
      gray = master;
    else
      cv::resize(master, gray, cv::Size(n, n), 0, 0, cv::INTER_AREA);
    // Fully opaque inside; the silhouette comes from bilinear sampling against
    // the transparent (0, 0) border, so it is anti-aliased too.
    cv::Mat alpha(n, n, CV_8U, cv::Scalar(255));
    TextureLevel level;
    cv::merge(std::vector<cv::Mat>{gray, alpha}, level.premultiplied);
    level.texelM = extentM / n;
    level.markerSideTexels = markerSideM_ / level.texelM;
    levels_.push_back(std::move(level));
    if (last) break;
  }
  return okStatus();
}

const SceneRenderer::TextureLevel& SceneRenderer::levelFor(double markerSidePx) const {
  const TextureLevel* best = &levels_.front();
  double bestErr = 1e300;
  for (const TextureLevel& l : levels_) {
    const double err = std::abs(std::log(l.markerSideTexels / std::max(kTexelsPerPixel * markerSidePx, 1.0)));
    if (err < bestErr) {
      bestErr = err;
      best = &l;
    }
  }
  return *best;
}

void SceneRenderer::buildNoiseBank(double sigma) {
  const int w = intrinsics_.width + kNoisePad, h = intrinsics_.height + kNoisePad;
  cv::RNG rng(hashKey(scenario_.spec().seed, kStreamCameraPixels, 0));
  noisePos_.assign(kNoiseBankSize, cv::Mat());
  noiseNeg_.assign(kNoiseBankSize, cv::Mat());
  cv::Mat n(h, w, CV_32F);
  for (int i = 0; i < kNoiseBankSize; ++i) {
    rng.fill(n, cv::RNG::NORMAL, 0.0, sigma);
    // Rounded and split into positive and negative parts so that applying it
    // is two saturating (SIMD) passes: clamp(x + n) = (x + n+) - n-.
    cv::Mat pos = cv::max(n, 0.0), neg = cv::max(-n, 0.0);
    pos.convertTo(noisePos_[i], CV_8U);
    neg.convertTo(noiseNeg_[i], CV_8U);
  }
  noiseSigma_ = sigma;
}

void SceneRenderer::addNoise(cv::Mat& image, double sigma, uint64_t frameIndex) {
  if (sigma <= 0) return;
  if (sigma != noiseSigma_) buildNoiseBank(sigma);
  const uint64_t h = hashKey(scenario_.spec().seed, kStreamCameraPixels, frameIndex);
  const size_t which = h % kNoiseBankSize;
  const int ox = static_cast<int>((h >> 16) % kNoisePad);
  const int oy = static_cast<int>((h >> 32) % kNoisePad);
  const cv::Rect roi(ox, oy, image.cols, image.rows);
  cv::add(image, noisePos_[which](roi), image);
  cv::subtract(image, noiseNeg_[which](roi), image);
}

void SceneRenderer::drawMarker(const Mat3& hPlane, const cv::Rect& box, const TextureLevel& level) {
  // Marker plane to texture coordinates (texel centres at integers, row 0 at +y).
  const double e = textureHalfExtentM_, tx = level.texelM;
  Mat3 toTexture;
  toTexture << 1 / tx, 0, e / tx - 0.5, 0, -1 / tx, e / tx - 0.5, 0, 0, 1;
  const Mat3 m = toTexture * hPlane.inverse();

  mapX_.create(box.height, box.width, CV_32F);
  mapY_.create(box.height, box.width, CV_32F);
  // Single precision is plenty here (texture coordinates < 2^12, error
  // < 1e-3 texel) and lets the compiler vectorise the branch-free loop.
  const auto f = [&](int row, int col) { return static_cast<float>(m(row, col)); };
  const float m00 = f(0, 0), m01 = f(0, 1), m02 = f(0, 2), m10 = f(1, 0), m11 = f(1, 1), m12 = f(1, 2);
  const float m20 = f(2, 0), m21 = f(2, 1), m22 = f(2, 2);
  for (int v = 0; v < box.height; ++v) {
    const float* rx = rayX_.ptr<float>(box.y + v) + box.x;
    const float* ry = rayY_.ptr<float>(box.y + v) + box.x;
    float* mx = mapX_.ptr<float>(v);
    float* my = mapY_.ptr<float>(v);
    for (int u = 0; u < box.width; ++u) {
      const float x = rx[u], y = ry[u];
      const float wz = m20 * x + m21 * y + m22;
      // wz <= 0: the ray meets the plane behind the camera; sample nothing.
      const bool front = wz > 1e-9f;
      const float inv = 1.0f / (front ? wz : 1.0f);
      mx[u] = front ? (m00 * x + m01 * y + m02) * inv : -1e6f;
      my[u] = front ? (m10 * x + m11 * y + m12) * inv : -1e6f;
    }
  }
  cv::remap(level.premultiplied, patch_, mapX_, mapY_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0, 0));
  cv::Mat dst = scratch_(box);
  for (int v = 0; v < box.height; ++v) {
    const uchar* p = patch_.ptr<uchar>(v);
    uchar* d = dst.ptr<uchar>(v);
    for (int u = 0; u < box.width; ++u) {
      const int value = p[2 * u], alpha = p[2 * u + 1];
      if (alpha == 0) continue;
      const int out = value + (d[u] * (255 - alpha) + 127) / 255;
      d[u] = static_cast<uchar>(std::min(out, 255));
    }
  }
}

std::vector<cv::Point> SceneRenderer::occluderPolygon(const Pose& tCA, double fraction, OcclusionSide side) const {
  // A gloved hand lying over the marker from one side, in the marker plane:
  // the covered band [-h - reach, -h + fraction * s] along the side's inward
  // axis, with a fingers-like wavy edge. Full occlusion reaches past the
  // quiet zone so nothing of the pattern shows.
  const double s = markerSideM_, h = s / 2;
  const double reach = 0.6 * s;
  const double span = h + 0.5 * s;
  const double edge = fraction >= 1.0 ? h + (kQuietZone + kRim + 0.1) * s : -h + fraction * s;
  const uint64_t seed = scenario_.spec().seed;
  const double phase = 2 * kPi * uniform01(seed, kStreamGlove, static_cast<uint64_t>(side));
  constexpr int kSteps = 48;
  std::vector<std::pair<double, double>> uv;  // (inward, along)
  for (int i = 0; i <= kSteps; ++i) {
    const double along = -span + 2 * span * i / kSteps;
    const double wiggle = kGloveWiggle * s * std::sin(4 * kPi * along / s + phase);
    uv.emplace_back(edge + wiggle, along);
  }
  for (int i = kSteps; i >= 0; --i) uv.emplace_back(-h - reach, -span + 2 * span * i / kSteps);

  std::vector<cv::Point> poly;
  poly.reserve(uv.size());
  constexpr int kShift = 4;  // fillPoly sub-pixel bits
  const Mat3 planeToRays = placementOf(tCA).planeToRays;
  for (const auto& [in, along] : uv) {
    double a = 0, b = 0;
    switch (side) {
      case OcclusionSide::kLeft: a = in; b = along; break;
      case OcclusionSide::kRight: a = -in; b = along; break;
      case OcclusionSide::kTop: a = along; b = -in; break;
      case OcclusionSide::kBottom: a = along; b = in; break;
    }
    const auto px = projectPlane(intrinsics_, planeToRays, a, b);
    if (!px) return {};
    poly.emplace_back(static_cast<int>(std::lround((px->x()) * (1 << kShift))),
                      static_cast<int>(std::lround((px->y()) * (1 << kShift))));
  }
  return poly;
}

SceneRenderer::Placement SceneRenderer::placementOf(const Pose& tCA) const {
  // A perfect print: x ~ [r1 r2 t](a, b, 1).
  Placement p;
  p.cameraMarker = tCA;
  const Mat3 r = tCA.q.toRotationMatrix();
  p.planeToRays.col(0) = r.col(0);
  p.planeToRays.col(1) = r.col(1);
  p.planeToRays.col(2) = tCA.t;
  const auto corners = markerCorners(markerSideM_);
  for (size_t i = 0; i < 4; ++i) p.cornersC[i] = tCA.apply(corners[i]);
  return p;
}

SceneRenderer::Placement SceneRenderer::placementAt(TimeNs t) const {
  const MarkerSpec& m = scenario_.spec().marker;
  const CameraSimModel& cam = scenario_.spec().camera;
  const auto nominal = markerCorners(markerSideM_);
  Placement p = placementOf(scenario_.truth(t).cameraMarker);
  const bool perfect = m.printScale == 1.0 && cam.lineTimeUs <= 0.0 &&
                       std::all_of(m.cornerErrorM.begin(), m.cornerErrorM.end(), [](const Vec3& e) { return e.isZero(); });
  if (perfect) return p;
  // Row time at this render size (the line time is given at the native height).
  const double lineNs = cam.lineTimeUs * 1e3 * cam.intrinsics.height / intrinsics_.height;
  std::array<Eigen::Vector2d, 4> plane;
  for (size_t i = 0; i < 4; ++i) {
    const Vec3 printed = nominal[i] * m.printScale + m.cornerErrorM[i];
    plane[i] = nominal[i].head<2>();
    Vec3 c = p.cameraMarker.apply(printed);
    // The corner is seen when its row is exposed; two fixed-point steps
    // settle the row to far below a pixel at any plausible motion.
    for (int it = 0; it < 2 && lineNs > 0; ++it) {
      const auto px = intrinsics_.project(c);
      if (!px) break;
      const TimeNs at = t + static_cast<TimeNs>(std::llround(lineNs * (px->y() - 0.5 * intrinsics_.height)));
      c = scenario_.truth(at).cameraMarker.apply(printed);
    }
    p.cornersC[i] = c;
  }
  if (std::all_of(p.cornersC.begin(), p.cornersC.end(), [](const Vec3& c) { return c.z() > 1e-6; }))
    p.planeToRays = homographyFromCorners(plane, p.cornersC);
  return p;
}

RenderedFrame SceneRenderer::render(TimeNs t, uint64_t frameIndex) {
  const GroundTruth g = scenario_.truth(t);
  const CameraSimModel& cam = scenario_.spec().camera;
  RenderOptions o = nominalOptions();
  o.occludedFraction = g.occludedFraction;
  // Away from the camera's view (carried, or on the registration device).
  if (g.phase && (g.phase->kind == PhaseKind::kTransfer || g.phase->kind == PhaseKind::kRegistration))
    o.markerPresent = false;
  const auto& occlusions = scenario_.spec().occlusions;
  for (size_t i = 0; i < occlusions.size(); ++i)
    if (t >= occlusions[i].start && t < occlusions[i].end)
      o.occlusionSide = static_cast<OcclusionSide>(
          hashKey(scenario_.spec().seed, kStreamOcclusionSide, static_cast<uint64_t>(occlusions[i].start)) % 4);
  o.blackout = scenario_.faultActive(FaultKind::kCameraBlackout, t);
  const Placement mid = placementAt(t);

  // Motion blur: average sub-exposures spread over the exposure, as many as
  // keep each step of the corners' motion under half a pixel.
  int steps = 1;
  const TimeNs exposure = static_cast<TimeNs>(std::llround(cam.exposureUs * 1e3));
  if (cam.motionBlur && o.markerPresent && !o.blackout && exposure > 0) {
    const Placement a = placementAt(t - exposure / 2), b = placementAt(t + exposure / 2);
    double motionPx = 0;
    for (size_t i = 0; i < 4; ++i) {
      const auto pa = intrinsics_.project(a.cornersC[i]), pb = intrinsics_.project(b.cornersC[i]);
      if (pa && pb) motionPx = std::max(motionPx, (*pa - *pb).norm());
    }
    steps = std::clamp(static_cast<int>(std::ceil(motionPx / 0.5)), 1, 8);
  }
  RenderedFrame f;
  if (steps == 1) {
    f = renderPlaced(mid, o, frameIndex);
  } else {
    RenderOptions clean = o;
    clean.noiseSigma = 0;
    cv::Mat acc(intrinsics_.height, intrinsics_.width, CV_32F, cv::Scalar(0));
    for (int k = 0; k < steps; ++k) {
      const TimeNs at = t - exposure / 2 + exposure * (2 * k + 1) / (2 * steps);
      const RenderedFrame sub = renderPlaced(placementAt(at), clean, frameIndex);
      cv::accumulate(sub.image, acc);
    }
    f = renderPlaced(mid, clean, frameIndex);  // the frame's metadata and corners: the exposure's middle
    acc.convertTo(f.image, CV_8U, 1.0 / steps);
    addNoise(f.image, o.noiseSigma, frameIndex);
  }
  f.scenarioTime = t;
  return f;
}

RenderedFrame SceneRenderer::render(const Pose& tCA, const RenderOptions& o, uint64_t frameIndex) {
  return renderPlaced(placementOf(tCA), o, frameIndex);
}

RenderedFrame SceneRenderer::renderPlaced(const Placement& placement, const RenderOptions& o, uint64_t frameIndex) {
  const Pose& tCA = placement.cameraMarker;
  RenderedFrame f;
  f.cameraMarker = tCA;
  f.frameIndex = frameIndex;
  f.exposureUs = o.exposureUs;
  f.analogueGain = o.analogueGain;
  f.blackout = o.blackout;
  f.occludedFraction = o.markerPresent ? std::clamp(o.occludedFraction, 0.0, 1.0) : 1.0;
  f.cornersInFront = true;
  f.cornersInImage = true;
  double sidePx = 0;
  for (int i = 0; i < 4; ++i) {
    const auto px = intrinsics_.project(placement.cornersC[static_cast<size_t>(i)]);
    if (!px) {
      f.cornersInFront = f.cornersInImage = false;
      f.corners[i] = Eigen::Vector2d::Constant(std::nan(""));
      continue;
    }
    f.corners[i] = *px;
    if (!intrinsics_.inImage(*px)) f.cornersInImage = false;
  }
  if (f.cornersInFront)
    for (int i = 0; i < 4; ++i) sidePx += 0.25 * (f.corners[i] - f.corners[(i + 1) % 4]).norm();

  if (o.blackout) {
    f.image = cv::Mat::zeros(intrinsics_.height, intrinsics_.width, CV_8U);
    return f;
  }
  if (o.blurSigmaPx != blurredSigma_) {
    if (o.blurSigmaPx > 0)
      cv::GaussianBlur(background_, blurredBackground_, cv::Size(), o.blurSigmaPx, o.blurSigmaPx);
    else
      blurredBackground_ = background_.clone();
    blurredSigma_ = o.blurSigmaPx;
  }
  f.image = blurredBackground_.clone();

  // The image region the marker (texture outline, densely sampled for the
  // distortion) and the occluder can touch.
  cv::Rect dirty;
  bool anyBehind = false;
  std::vector<cv::Point2f> outline;
  if (o.markerPresent) {
    const double e = textureHalfExtentM_;
    constexpr int kN = 8;
    for (int i = 0; i < kN; ++i) {
      const double s = -e + 2 * e * i / kN;
      for (const auto& [a, b] : {std::pair{s, -e}, std::pair{e, s}, std::pair{-s, e}, std::pair{-e, -s}}) {
        const auto px = projectPlane(intrinsics_, placement.planeToRays, a, b);
        if (!px) {
          anyBehind = true;
          continue;
        }
        outline.emplace_back(static_cast<float>(px->x()), static_cast<float>(px->y()));
      }
    }
  }
  const cv::Size size(intrinsics_.width, intrinsics_.height);
  if (o.markerPresent && !outline.empty()) {
    cv::Rect box = anyBehind ? cv::Rect(0, 0, size.width, size.height) : cv::boundingRect(outline);
    box = clipRect(cv::Rect(box.x - 2, box.y - 2, box.width + 4, box.height + 4), size);
    if (!box.empty()) {
      const double texels = sidePx > 0 ? sidePx : 0.5 * std::max(box.width, box.height);
      drawMarker(placement.planeToRays, box, levelFor(texels));
      dirty = box;
      f.markerDrawn = true;
    }
  }
  if (o.markerPresent && f.occludedFraction > 0) {
    const std::vector<cv::Point> poly = occluderPolygon(tCA, f.occludedFraction, o.occlusionSide);
    if (!poly.empty()) {
      cv::fillPoly(scratch_, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(kGloveGray), cv::LINE_AA, 4);
      std::vector<cv::Point> px;
      for (const cv::Point& p : poly) px.emplace_back(p.x >> 4, p.y >> 4);
      const cv::Rect pb = cv::boundingRect(px);
      dirty |= clipRect(cv::Rect(pb.x - 2, pb.y - 2, pb.width + 4, pb.height + 4), size);
    }
  }
  if (!dirty.empty()) {
    // Blur the composited region (with its surroundings so the seam matches
    // the pre-blurred background), then restore the scratch background.
    const int margin = o.blurSigmaPx > 0 ? static_cast<int>(std::ceil(4 * o.blurSigmaPx)) + 1 : 0;
    const cv::Rect region = clipRect(cv::Rect(dirty.x - margin, dirty.y - margin, dirty.width + 2 * margin,
                                              dirty.height + 2 * margin),
                                     size);
    if (o.blurSigmaPx > 0) {
      cv::Mat out = f.image(region);
      cv::GaussianBlur(scratch_(region), out, cv::Size(), o.blurSigmaPx, o.blurSigmaPx);
    } else {
      scratch_(region).copyTo(f.image(region));
    }
    background_(dirty).copyTo(scratch_(dirty));
  }

  const double gain = o.brightness * (o.exposureUs * o.analogueGain) / (nominalExposureUs_ * nominalGain_);
  if (std::abs(gain - 1.0) > 1e-9) f.image.convertTo(f.image, CV_8U, gain);
  addNoise(f.image, o.noiseSigma, frameIndex);
  return f;
}

}  // namespace paonav::tracker::sim
