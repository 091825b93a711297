// Scene renderer speed: one 1280x720 frame of the simulated camera (the
// tracker must sustain 60 fps with encoding on a 2-core machine).

#include <benchmark/benchmark.h>

#include "paonav/common/scenario.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace {

using paonav::tracker::sim::SceneRenderer;

void BM_RenderScenarioFrame(benchmark::State& state) {
  const auto scenario = paonav::Scenario::builtIn();
  auto renderer = SceneRenderer::create(scenario, static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  if (!renderer.ok()) {
    state.SkipWithError(renderer.error().describe().c_str());
    return;
  }
  const paonav::TimeNs t0 = scenario.trackingStart();
  uint64_t k = 0;
  for (auto _ : state) {
    // Walk the timeline at 60 fps so poses (and box sizes) vary as in use.
    auto f = renderer->render(t0 + static_cast<paonav::TimeNs>(k * 16'666'667), k);
    benchmark::DoNotOptimize(f.image.data);
    ++k;
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderScenarioFrame)->Name("render/scenario")->ArgNames({"w", "h"})->Args({1280, 720})->Args({640, 480})->Args({1920, 1080})->Unit(benchmark::kMillisecond);

void BM_RenderCloseMarker(benchmark::State& state) {
  // Worst case for the per-frame work: the marker close and large in the image.
  auto renderer = SceneRenderer::create(paonav::Scenario::builtIn(), 1280, 720);
  if (!renderer.ok()) {
    state.SkipWithError(renderer.error().describe().c_str());
    return;
  }
  const paonav::Pose pose{paonav::Quat(paonav::rotX(paonav::kPi)), paonav::Vec3(0, 0, 0.08)};
  auto options = renderer->nominalOptions();
  options.occludedFraction = state.range(0) / 100.0;
  uint64_t k = 0;
  for (auto _ : state) {
    auto f = renderer->render(pose, options, k++);
    benchmark::DoNotOptimize(f.image.data);
  }
}
BENCHMARK(BM_RenderCloseMarker)->Name("render/close_marker/1280x720")->ArgName("occluded_pct")->Arg(0)->Arg(40)->Unit(benchmark::kMillisecond);

}  // namespace
