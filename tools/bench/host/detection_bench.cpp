// Detection cost per frame at 640x480, 1280x720 and 1920x1080 on the same
// rendered frames (the built-in scenario's reorientation poses, sensor noise
// and blur): our tracking (ROI) mode with the predicted corners a few pixels
// off as the IMU would give them, our full-frame mode, and
// cv::aruco::detectMarkers in its default and its ArUco3 mode.
// Goals (issue 5): ROI >= 3x faster than ArUco3 and >= 20x faster than the
// default at 1280x720; full-frame no slower than the default.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>

#include "paonav/common/scenario.h"
#include "paonav/host/detection/marker_detector.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace {

using namespace paonav;
using namespace paonav::host;

struct FrameSet {
  std::vector<cv::Mat> images;
  std::vector<MarkerCornersPx> predicted;  // true corners shifted as an IMU prediction would be
};

const FrameSet& frames(int w, int h) {
  static std::map<std::pair<int, int>, FrameSet> cache;
  auto it = cache.find({w, h});
  if (it != cache.end()) return it->second;
  const Scenario sc = Scenario::builtIn();
  auto renderer = tracker::sim::SceneRenderer::create(sc, w, h).value();
  FrameSet set;
  const auto holds = sc.phasesOfKind(PhaseKind::kReorientHold);
  uint64_t k = 0;
  for (const Phase* p : holds) {
    if (sc.occludedFraction(p->mid()) > 0.0) continue;
    const tracker::sim::RenderedFrame f = renderer.render(p->mid(), k++);
    if (!f.cornersInImage) continue;
    set.images.push_back(f.image);
    MarkerCornersPx c;
    const double shift = 0.004 * w;  // ~5 px at 1280: last position + IMU orientation
    for (size_t i = 0; i < 4; ++i) c[i] = f.corners[i] + Eigen::Vector2d(shift, -0.6 * shift);
    set.predicted.push_back(c);
  }
  return cache.emplace(std::make_pair(w, h), std::move(set)).first->second;
}

std::map<std::string, double> g_msPerFrame;  // "<mode> <w>x<h>" -> ms
std::map<std::string, double> g_foundRate;

void record(benchmark::State& state, const std::string& mode, double totalMs, int found, int tried) {
  const std::string key = mode + " " + std::to_string(state.range(0)) + "x" + std::to_string(state.range(1));
  g_msPerFrame[key] = totalMs / static_cast<double>(std::max(tried, 1));
  g_foundRate[key] = static_cast<double>(found) / std::max(tried, 1);
  state.counters["found"] = g_foundRate[key];
}

MarkerDetector ourDetector() {
  MarkerDetectorOptions o;
  const Scenario sc = Scenario::builtIn();
  o.dictionary = sc.spec().marker.dictionary;
  o.markerId = sc.spec().marker.id;
  return MarkerDetector::create(o).value();
}

void BM_OursRoi(benchmark::State& state) {
  const FrameSet& fs = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const MarkerDetector det = ourDetector();
  size_t i = 0;
  int found = 0, tried = 0;
  double ms = 0.0;
  for (auto _ : state) {
    const size_t k = i++ % fs.images.size();
    const auto t = std::chrono::steady_clock::now();
    auto r = det.detect(fs.images[k], fs.predicted[k]);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    found += r.ok() && r->found && r->mode == DetectionMode::kRoi;
    ++tried;
  }
  record(state, "ours-roi", ms, found, tried);
}

void BM_OursFull(benchmark::State& state) {
  const FrameSet& fs = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const MarkerDetector det = ourDetector();
  size_t i = 0;
  int found = 0, tried = 0;
  double ms = 0.0;
  for (auto _ : state) {
    const size_t k = i++ % fs.images.size();
    const auto t = std::chrono::steady_clock::now();
    auto r = det.detect(fs.images[k], std::nullopt);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    found += r.ok() && r->found;
    ++tried;
  }
  record(state, "ours-full", ms, found, tried);
}

// tuned: ArUco3 as its authors intend it, with the marker-size prior that
// lets it threshold a downscaled image (the marker is >= ~8 % of the frame
// width here): minMarkerLengthRatioOriginalImg = 0.05.
void arucoBench(benchmark::State& state, bool aruco3, const char* name, bool tuned = false) {
  const FrameSet& fs = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->useAruco3Detection = aruco3;
  if (tuned) params->minMarkerLengthRatioOriginalImg = 0.05f;
  const int id = Scenario::builtIn().spec().marker.id;
  size_t i = 0;
  int found = 0, tried = 0;
  double ms = 0.0;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  for (auto _ : state) {
    const size_t k = i++ % fs.images.size();
    const auto t = std::chrono::steady_clock::now();
    cv::aruco::detectMarkers(fs.images[k], dict, corners, ids, params);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    found += std::find(ids.begin(), ids.end(), id) != ids.end();
    ++tried;
  }
  record(state, name, ms, found, tried);
}
void BM_ArucoDefault(benchmark::State& state) { arucoBench(state, false, "aruco-default"); }
void BM_Aruco3(benchmark::State& state) { arucoBench(state, true, "aruco3"); }
void BM_Aruco3Tuned(benchmark::State& state) { arucoBench(state, true, "aruco3-tuned", true); }

// Process CPU time: cv::aruco runs parallel_for over the cores, ours is one thread.
#define SIZES                                                                                  \
  ->Args({640, 480})->Args({1280, 720})->Args({1920, 1080})->Unit(benchmark::kMillisecond) \
      ->MeasureProcessCPUTime()->UseRealTime()
BENCHMARK(BM_OursRoi) SIZES;
BENCHMARK(BM_OursFull) SIZES;
BENCHMARK(BM_ArucoDefault) SIZES;
BENCHMARK(BM_Aruco3) SIZES;
BENCHMARK(BM_Aruco3Tuned) SIZES;

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::printf("\nper-frame detection cost, ms (found rate)\n%-11s %16s %16s %16s %16s %16s   roi vs aruco3 / vs "
              "default / vs aruco3-tuned, full vs default\n",
              "size", "ours-roi", "ours-full", "aruco-default", "aruco3", "aruco3-tuned");
  for (const char* size : {"640x480", "1280x720", "1920x1080"}) {
    auto get = [&](const char* mode) { return g_msPerFrame[std::string(mode) + " " + size]; };
    auto rate = [&](const char* mode) { return g_foundRate[std::string(mode) + " " + size]; };
    const double roi = std::max(get("ours-roi"), 1e-9);
    std::printf("%-11s %9.3f (%4.2f) %9.3f (%4.2f) %9.3f (%4.2f) %9.3f (%4.2f) %9.3f (%4.2f)   %5.1fx / %5.1fx / %5.1fx, "
                "%5.2fx\n",
                size, get("ours-roi"), rate("ours-roi"), get("ours-full"), rate("ours-full"), get("aruco-default"),
                rate("aruco-default"), get("aruco3"), rate("aruco3"), get("aruco3-tuned"), rate("aruco3-tuned"),
                get("aruco3") / roi, get("aruco-default") / roi, get("aruco3-tuned") / roi,
                get("aruco-default") / std::max(get("ours-full"), 1e-9));
  }
  return 0;
}
