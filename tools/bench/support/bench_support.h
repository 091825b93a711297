#pragma once
// What every paonav-bench benchmark shares: wall and whole-process CPU time
// per iteration, and a registry of those figures so that main() can print
// the ratios against OpenCV after one run.
//
// Why process CPU: Google Benchmark's cpu_time is the calling thread's only
// (unless MeasureProcessCPUTime), and cv::aruco::detectMarkers spreads its
// work over OpenCV's thread pool, so the calling thread's time under-counts
// it. CLOCK_PROCESS_CPUTIME_ID sums every thread of the process (OpenCV's
// pool, ZeroMQ's I/O thread), which is what a shared 2-core board pays.

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

namespace paonav::bench {

// CPU time of all threads of this process, ns (CLOCK_PROCESS_CPUTIME_ID).
int64_t processCpuNs();

// One benchmark's cost per iteration, ms.
struct Figure {
  double wallMs = 0.0;
  double cpuMs = 0.0;   // whole process
};

// Wall and process CPU over a benchmark's timed loop. Construct it right
// before `for (auto _ : state)`, call finish() right after: it sets the
// counters wall_ms and process_cpu_ms (per iteration) and records the figure
// under `name` (the benchmark's registered name: Google Benchmark 1.7's
// State does not expose it).
class LoopTimer {
 public:
  LoopTimer(benchmark::State& state, std::string name);
  Figure finish();

 private:
  benchmark::State& state_;
  std::string name_;
  std::chrono::steady_clock::time_point wall0_;
  int64_t cpu0_ = 0;
};

// Figures by benchmark name ("detect/paonav_roi/1280x720/30cm"); the last
// run of a name wins (repetitions overwrite).
void recordFigure(const std::string& name, const Figure& f);
std::optional<Figure> figure(const std::string& name);
const std::map<std::string, Figure>& figures();

// "1280x720"
std::string sizeName(int width, int height);

}  // namespace paonav::bench
