// paonav-bench: every stage of the frame path in one Google Benchmark run,
// then the ratios against OpenCV from the same run. Benchmark names carry
// stage/implementation/size[/distance]:
//   detect/{opencv_default,opencv_aruco3,paonav_full,paonav_roi}/WxH/Dcm
//   decode/jpeg/WxH   pose/ippe/WxH/Dcm   fuse/<filter>/{imu_step,marker_update}
//   host/frame/WxH    host/imu_sample/1280x720
//   encode/jpeg/...   render/...          (the tracking unit's per-frame work)
// Each reports wall time and, as counters, wall_ms and process_cpu_ms per
// iteration (every thread of the process: OpenCV's pool, ZeroMQ's I/O).
// Usual Google Benchmark flags apply: --benchmark_filter=detect/ ,
// --benchmark_format=json (the ratio table then goes to stderr),
// --benchmark_min_time=0.2 for a quicker run.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>

#include <opencv2/core.hpp>

#include "bench_support.h"
#include "detection_frames.h"

namespace {

using paonav::bench::figure;
using paonav::bench::Figure;

std::string cm(double d) { return std::to_string(static_cast<int>(d * 100 + 0.5)) + "cm"; }

// "  12.3x" or "     -" when a figure is missing (filtered out).
std::string ratio(const std::optional<Figure>& num, const std::optional<Figure>& den, bool cpu) {
  if (!num || !den) return "     -";
  const double d = cpu ? den->cpuMs : den->wallMs;
  const double n = cpu ? num->cpuMs : num->wallMs;
  if (!(d > 0.0)) return "     -";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%5.1fx", n / d);
  return buf;
}

std::string ms(const std::optional<Figure>& f, bool cpu) {
  if (!f) return "      -";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%7.3f", cpu ? f->cpuMs : f->wallMs);
  return buf;
}

void printRatios(FILE* out) {
  bool any = false;
  for (const auto& s : paonav::bench::kSizes)
    for (const double d : paonav::bench::kDistancesM)
      any = any || figure("detect/paonav_roi/" + paonav::bench::sizeName(s.width, s.height) + "/" + cm(d));
  if (!any) return;
  std::fprintf(out,
               "\nDetection, ms per frame (wall / whole-process CPU), OpenCV on %d thread(s); ratios = OpenCV / paonav\n"
               "%-16s %-17s %-17s %-17s %-17s | %-13s %-13s %-13s\n",
               cv::getNumThreads(), "size/distance", "opencv_default", "opencv_aruco3", "paonav_full", "paonav_roi",
               "roi:aruco3", "roi:default", "full:default");
  for (const auto& s : paonav::bench::kSizes)
    for (const double d : paonav::bench::kDistancesM) {
      const std::string key = paonav::bench::sizeName(s.width, s.height) + "/" + cm(d);
      const auto def = figure("detect/opencv_default/" + key), a3 = figure("detect/opencv_aruco3/" + key);
      const auto full = figure("detect/paonav_full/" + key), roi = figure("detect/paonav_roi/" + key);
      std::fprintf(out, "%-16s %s/%s %s/%s %s/%s %s/%s | %s/%s %s/%s %s/%s\n", key.c_str(), ms(def, false).c_str(),
                   ms(def, true).c_str(), ms(a3, false).c_str(), ms(a3, true).c_str(), ms(full, false).c_str(),
                   ms(full, true).c_str(), ms(roi, false).c_str(), ms(roi, true).c_str(), ratio(a3, roi, false).c_str(),
                   ratio(a3, roi, true).c_str(), ratio(def, roi, false).c_str(), ratio(def, roi, true).c_str(),
                   ratio(def, full, false).c_str(), ratio(def, full, true).c_str());
    }
  std::fprintf(out, "(each ratio: wall/CPU; goals: roi:aruco3 >= 3x, roi:default >= 20x, full:default >= 1x)\n");
  for (const auto& s : paonav::bench::kSizes) {
    const std::string size = paonav::bench::sizeName(s.width, s.height);
    const auto path = figure("host/frame/" + size);
    if (!path) continue;
    std::fprintf(out, "host path per frame %-10s %s ms wall, %s ms CPU: %.0f %% of a core at 60 fps\n", size.c_str(),
                 ms(path, false).c_str(), ms(path, true).c_str(), path->cpuMs * 60.0 / 10.0);
  }
}

}  // namespace

static constexpr const char* kUsage =
    "paonav-bench: the frame path stage by stage, against OpenCV where OpenCV does the same job.\n"
    "Names: stage/implementation/size[/marker distance], e.g.\n"
    "  detect/opencv_default/1280x720/30cm  detect/opencv_aruco3/...  detect/paonav_full/...  detect/paonav_roi/...\n"
    "  decode/jpeg/WxH  pose/ippe/WxH/Dcm  fuse/<filter>/{imu_step,marker_update}\n"
    "  host/frame/WxH (decode -> detect -> pose -> fuse -> angles -> publish)  host/imu_sample/1280x720\n"
    "  encode/jpeg/1280x720/quality:Q  encode/raw/...  render/...  tracker/sim_frame/...\n"
    "Counters: wall_ms and process_cpu_ms per iteration (every thread of the process); detect/ also\n"
    "found, ids_ok, corner_mean_px, corner_max_px, corner_radial_bias_px, within_0p1px (checked against\n"
    "the rendered truth before timing), opencv_threads, and for ArUco3 the tuned minMarkerLengthRatio.\n"
    "After the run: the detection table with the ratios OpenCV / paonav (stderr with JSON output).\n"
    "Examples: paonav-bench --benchmark_filter=detect/ --benchmark_min_time=0.2\n"
    "          paonav-bench --benchmark_format=json > bench.json\n\n";

int main(int argc, char** argv) {
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    json = json || std::strcmp(argv[i], "--benchmark_format=json") == 0;
    if (std::strcmp(argv[i], "--help") == 0) std::fputs(kUsage, stdout);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("opencv_threads", std::to_string(cv::getNumThreads()));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  printRatios(json ? stderr : stdout);
  return 0;
}
