#include "bench_support.h"

#include <time.h>

#include <algorithm>
#include <utility>

namespace paonav::bench {
namespace {

std::map<std::string, Figure>& registry() {
  static std::map<std::string, Figure> r;
  return r;
}

}  // namespace

int64_t processCpuNs() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

LoopTimer::LoopTimer(benchmark::State& state, std::string name)
    : state_(state), name_(std::move(name)), wall0_(std::chrono::steady_clock::now()), cpu0_(processCpuNs()) {}

Figure LoopTimer::finish() {
  const double wallNs = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - wall0_).count();
  const double cpuNs = static_cast<double>(processCpuNs() - cpu0_);
  const double n = static_cast<double>(std::max<benchmark::IterationCount>(state_.iterations(), 1));
  Figure f{wallNs / n * 1e-6, cpuNs / n * 1e-6};
  state_.counters["wall_ms"] = f.wallMs;
  state_.counters["process_cpu_ms"] = f.cpuMs;
  recordFigure(name_, f);
  return f;
}

void recordFigure(const std::string& name, const Figure& f) { registry()[name] = f; }

std::optional<Figure> figure(const std::string& name) {
  auto it = registry().find(name);
  if (it == registry().end()) return std::nullopt;
  return it->second;
}

const std::map<std::string, Figure>& figures() { return registry(); }

std::string sizeName(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

}  // namespace paonav::bench
