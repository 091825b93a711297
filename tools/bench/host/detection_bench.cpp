// detect/<detector>/<size>/<distance>: marker detection cost per frame on the
// same rendered frames (detection_frames.h) for
//   opencv_default  cv::aruco::detectMarkers with its default parameters;
//   opencv_aruco3   its ArUco3 mode tuned for the marker's size (below);
//   paonav_full     our full-frame search (global Otsu threshold);
//   paonav_roi      our tracking mode: the predicted corners a few px off.
// Before timing, each detector runs once on every frame and its result is
// checked against the truth; the counters say how it did:
//   found        fraction of frames with the marker's id detected
//   ids_ok       fraction with exactly the marker's id and nothing else
//   corner_mean_px / corner_max_px   corner error against the truth
//   corner_radial_bias_px  mean signed error along centre->corner (outward
//                positive): a bias, where the mean error is not noise
//   within_0p1px fraction of frames with all four corners within 0.1 px
//   opencv_threads  cv::getNumThreads() (OpenCV's pool; ours is one thread)
//
// ArUco3 tuning: the mode thresholds and finds contours in a copy of the
// frame downscaled by 32 / (32 + maxDim * minMarkerLengthRatioOriginalImg)
// (minSideLengthCanonicalImg = 32), so the larger the ratio the faster and
// the likelier a small marker is lost. A user who knows the working distance
// sets it for the marker's size; here it is tuned as well as it can be, per
// frame set: the largest ratio, from 0.8 x the smallest marker side / maxDim
// down, at which ArUco3 still finds the marker, with the right id and its
// corners within 1 px, in every frame of the set (ratio 0: no downscaling).
// The rest stays at OpenCV's defaults; ArUco3 forces sub-pixel corner
// refinement itself. Goals (issue 17): ROI >= 3x this and >= 20x the
// default, wall and CPU; full frame no slower than the default.

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>

#include "bench_support.h"
#include "detection_frames.h"
#include "paonav/host/detection/marker_detector.h"

namespace paonav::bench {
namespace {

struct Detected {
  std::vector<int> ids;
  std::vector<host::MarkerCornersPx> corners;
};

class Detector {
 public:
  virtual ~Detector() = default;
  virtual void run(const DetectionFrame& f, Detected* out) = 0;
};

// cv::aruco::detectMarkers; minMarkerLengthRatio < 0: its default mode,
// otherwise ArUco3 with that ratio (0: ArUco3 without downscaling).
class OpenCvDetector final : public Detector {
 public:
  OpenCvDetector(const FrameSet& set, float minMarkerLengthRatio) : dict_(host::dictionaryByName(set.dictionary).value()) {
    params_ = cv::aruco::DetectorParameters::create();
    if (minMarkerLengthRatio >= 0.f) {
      params_->useAruco3Detection = true;
      params_->minMarkerLengthRatioOriginalImg = minMarkerLengthRatio;
    }
  }
  void run(const DetectionFrame& f, Detected* out) override {
    cv::aruco::detectMarkers(f.image, dict_, corners_, ids_, params_);
    out->ids = ids_;
    out->corners.resize(corners_.size());
    for (size_t m = 0; m < corners_.size(); ++m)
      for (size_t i = 0; i < 4; ++i) out->corners[m][i] = Eigen::Vector2d(corners_[m][i].x, corners_[m][i].y);
  }

 private:
  cv::Ptr<cv::aruco::Dictionary> dict_;
  cv::Ptr<cv::aruco::DetectorParameters> params_;
  std::vector<std::vector<cv::Point2f>> corners_;
  std::vector<int> ids_;
};

class PaonavDetector final : public Detector {
 public:
  PaonavDetector(const FrameSet& set, bool roi) : roi_(roi), det_(make(set)) {}
  void run(const DetectionFrame& f, Detected* out) override {
    out->ids.clear();
    out->corners.clear();
    auto r = roi_ ? det_.detect(f.image, f.predicted) : det_.detect(f.image, std::nullopt);
    // The ROI benchmark counts a find only in ROI mode (not by its fallback).
    if (!r.ok() || !r->found || (roi_ && r->mode != host::DetectionMode::kRoi)) return;
    out->ids.push_back(det_.options().markerId);
    out->corners.push_back(r->corners);
  }

 private:
  static host::MarkerDetector make(const FrameSet& set) {
    host::MarkerDetectorOptions o;
    o.dictionary = set.dictionary;
    o.markerId = set.markerId;
    return host::MarkerDetector::create(o).value();
  }
  bool roi_;
  host::MarkerDetector det_;
};

struct Check {
  double found = 0, idsOk = 0, within = 0;  // fractions of the frames
  double meanPx = -1, maxPx = -1, radialBiasPx = 0;
};

// Runs the detector once on every frame and compares with the truth.
Check checkAgainstTruth(Detector& det, const FrameSet& set) {
  Check k;
  int found = 0, idsOk = 0, within = 0, corners = 0;
  double sum = 0.0, worst = 0.0, radial = 0.0;
  Detected d;
  for (const DetectionFrame& f : set.frames) {
    det.run(f, &d);
    idsOk += d.ids.size() == 1 && d.ids[0] == set.markerId;
    const auto it = std::find(d.ids.begin(), d.ids.end(), set.markerId);
    if (it == d.ids.end()) continue;
    ++found;
    const host::MarkerCornersPx& c = d.corners[static_cast<size_t>(it - d.ids.begin())];
    const Eigen::Vector2d centre = 0.25 * (f.truth[0] + f.truth[1] + f.truth[2] + f.truth[3]);
    double frameWorst = 0.0;
    for (size_t i = 0; i < 4; ++i) {
      const double e = (c[i] - f.truth[i]).norm();
      radial += (c[i] - f.truth[i]).dot((f.truth[i] - centre).normalized());
      sum += e;
      ++corners;
      frameWorst = std::max(frameWorst, e);
    }
    worst = std::max(worst, frameWorst);
    within += frameWorst <= 0.1;
  }
  const double n = static_cast<double>(std::max<size_t>(set.frames.size(), 1));
  k.found = found / n;
  k.idsOk = idsOk / n;
  k.within = within / n;
  if (corners) {
    k.meanPx = sum / corners;
    k.maxPx = worst;
    k.radialBiasPx = radial / corners;
  }
  return k;
}

// The largest ArUco3 ratio that still finds the marker everywhere (above).
float tunedAruco3Ratio(const FrameSet& set) {
  const double top = 0.8 * set.minSidePx / std::max(set.width, set.height);
  for (const double scale : {1.0, 0.8, 0.65, 0.5, 0.4, 0.3, 0.25, 0.2, 0.15, 0.1, 0.05, 0.0}) {
    const auto ratio = static_cast<float>(top * scale);
    OpenCvDetector det(set, ratio);
    const Check k = checkAgainstTruth(det, set);
    if (k.found == 1.0 && k.idsOk == 1.0 && k.maxPx <= 1.0) return ratio;
  }
  return 0.f;
}

std::unique_ptr<Detector> makeDetector(const std::string& kind, const FrameSet& set, float* ratio) {
  if (kind == "opencv_default") return std::make_unique<OpenCvDetector>(set, -1.f);
  if (kind == "opencv_aruco3") {
    *ratio = tunedAruco3Ratio(set);
    return std::make_unique<OpenCvDetector>(set, *ratio);
  }
  if (kind == "paonav_full") return std::make_unique<PaonavDetector>(set, false);
  return std::make_unique<PaonavDetector>(set, true);
}

void setCounters(benchmark::State& state, const Check& k, const FrameSet& set) {
  state.counters["found"] = k.found;
  state.counters["ids_ok"] = k.idsOk;
  state.counters["within_0p1px"] = k.within;
  state.counters["corner_mean_px"] = k.meanPx;
  state.counters["corner_max_px"] = k.maxPx;
  state.counters["corner_radial_bias_px"] = k.radialBiasPx;
  state.counters["marker_side_px"] = 0.5 * (set.minSidePx + set.maxSidePx);
  state.counters["opencv_threads"] = cv::getNumThreads();
}

void runDetection(benchmark::State& state, const std::string& name, const std::string& kind, SizeCase size,
                  double distanceM) {
  const FrameSet& set = detectionFrames(size.width, size.height, distanceM);
  if (set.frames.empty()) {
    state.SkipWithError("no view of the marker lies inside the image");
    return;
  }
  float ratio = -1.f;
  std::unique_ptr<Detector> det = makeDetector(kind, set, &ratio);
  setCounters(state, checkAgainstTruth(*det, set), set);
  if (ratio >= 0.f) state.counters["minMarkerLengthRatio"] = ratio;
  Detected d;
  size_t i = 0;
  LoopTimer timer(state, name);
  for (auto _ : state) {
    det->run(set.frames[i++ % set.frames.size()], &d);
    benchmark::DoNotOptimize(d.ids.data());
  }
  timer.finish();
}

const bool registered = [] {
  for (const char* kind : {"opencv_default", "opencv_aruco3", "paonav_full", "paonav_roi"})
    for (const SizeCase& s : kSizes)
      for (const double d : kDistancesM) {
        const std::string name = std::string("detect/") + kind + "/" + sizeName(s.width, s.height) + "/" +
                                 std::to_string(static_cast<int>(std::lround(d * 100))) + "cm";
        benchmark::RegisterBenchmark(name.c_str(), [name, k = std::string(kind), s, d](benchmark::State& st) {
          runDetection(st, name, k, s, d);
        })->Unit(benchmark::kMillisecond)->UseRealTime();
      }
  return true;
}();

}  // namespace
}  // namespace paonav::bench
