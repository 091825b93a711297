// JPEG encoding of one 1280x720 gray frame (the goal: <= 3 ms per frame and
// a 60 fps stream under 25 Mbit/s at the default quality), by quality, on a
// rendered frame of the default scenario (nominal sensor noise, which is
// what makes camera JPEGs large). Counters: bytes per frame and Mbit/s at 60 fps.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>

#include "paonav/tracker/encoder.h"
#include "paonav/tracker/strip_encoder.h"

#if PAONAV_TRACKER_SIM
#include "paonav/common/scenario.h"
#include "paonav/tracker/sim/scene_renderer.h"
#endif

namespace {

using paonav::tracker::GrayView;
using paonav::tracker::JpegEncoder;

struct TestImage {
  std::string pixels;
  int width = 1280, height = 720;
};

const TestImage& testImage() {
  static const TestImage image = [] {
    TestImage t;
#if PAONAV_TRACKER_SIM
    const auto scenario = paonav::Scenario::builtIn();
    auto renderer = paonav::tracker::sim::SceneRenderer::create(scenario, t.width, t.height);
    const auto f = renderer->render(scenario.trackingStart(), 1);
    t.pixels.assign(reinterpret_cast<const char*>(f.image.data), f.image.total());
#else
    // Without the renderer: a gradient with hashed noise of similar strength.
    t.pixels.resize(static_cast<size_t>(t.width) * t.height);
    uint32_t h = 1;
    for (int y = 0; y < t.height; ++y)
      for (int x = 0; x < t.width; ++x) {
        h = h * 1664525u + 1013904223u;
        t.pixels[static_cast<size_t>(y) * t.width + x] = static_cast<char>(60 + (x + y) / 20 + ((h >> 24) & 7));
      }
#endif
    return t;
  }();
  return image;
}

void BM_JpegEncode(benchmark::State& state) {
  const TestImage& img = testImage();
  auto encoder = JpegEncoder::create();
  const GrayView view{reinterpret_cast<const uint8_t*>(img.pixels.data()), img.width, img.height, img.width};
  const int quality = static_cast<int>(state.range(0));
  std::string out;
  for (auto _ : state) {
    if (!encoder->encode(view, quality, &out).ok()) state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bytes_per_frame"] = static_cast<double>(out.size());
  state.counters["Mbit_s_at_60fps"] = static_cast<double>(out.size()) * 8 * 60 / 1e6;
}
BENCHMARK(BM_JpegEncode)
    ->Name("encode/jpeg/1280x720")
    ->ArgsProduct({{50, 60, 65, 70, 75, 80, 85, 90, 95}})
    ->ArgNames({"quality"})
    ->Unit(benchmark::kMillisecond);

// The default quality encoded in horizontal strips on that many threads and
// joined into one JPEG (strip_encoder.h), as paonav-tracker does: wall time
// is the frame's latency, process CPU its cost (both, per frame).
void BM_JpegEncodeStrips(benchmark::State& state) {
  const TestImage& img = testImage();
  auto encoder = paonav::tracker::StripJpegEncoder::create(static_cast<int>(state.range(0)));
  const GrayView view{reinterpret_cast<const uint8_t*>(img.pixels.data()), img.width, img.height, img.width};
  std::string out;
  for (auto _ : state) {
    if (!encoder->encode(view, paonav::tracker::kDefaultJpegQuality, &out).ok()) state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bytes_per_frame"] = static_cast<double>(out.size());
}
BENCHMARK(BM_JpegEncodeStrips)
    ->Name("encode/jpeg_strips/1280x720")
    ->ArgName("threads")
    ->Arg(1)->Arg(2)->Arg(4)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond);

#if PAONAV_TRACKER_SIM
// The stream over the whole default scenario (frames every 0.5 s of its
// timeline: near, far, tilted, occluded), at one quality: mean size and rate.
void BM_ScenarioStreamRate(benchmark::State& state) {
  const auto scenario = paonav::Scenario::builtIn();
  auto renderer = paonav::tracker::sim::SceneRenderer::create(scenario, 1280, 720);
  auto encoder = JpegEncoder::create();
  const int quality = static_cast<int>(state.range(0));
  std::string out;
  double bytes = 0, maxBytes = 0;
  uint64_t frames = 0;
  for (auto _ : state) {
    for (paonav::TimeNs t = 0; t < scenario.duration(); t += paonav::kNsPerSec / 2) {
      const auto f = renderer->render(t, frames);
      const GrayView view{f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])};
      if (!encoder->encode(view, quality, &out).ok()) state.SkipWithError("encode failed");
      bytes += static_cast<double>(out.size());
      maxBytes = std::max(maxBytes, static_cast<double>(out.size()));
      ++frames;
    }
  }
  state.counters["mean_bytes"] = bytes / static_cast<double>(frames);
  state.counters["mean_Mbit_s_at_60fps"] = bytes / static_cast<double>(frames) * 8 * 60 / 1e6;
  state.counters["max_Mbit_s_at_60fps"] = maxBytes * 8 * 60 / 1e6;
}
BENCHMARK(BM_ScenarioStreamRate)->Name("encode/stream_rate/1280x720")->ArgName("quality")->Arg(60)->Arg(65)->Arg(70)->Arg(75)->Iterations(1)->Unit(benchmark::kMillisecond);
#endif

#if PAONAV_TRACKER_SIM
// One frame of the simulated tracker's loop, as paonav-tracker runs it:
// render, JPEG at the default quality, CameraFrame serialization.
void BM_SimulatedTrackerFrame(benchmark::State& state) {
  const auto scenario = paonav::Scenario::builtIn();
  auto renderer = paonav::tracker::sim::SceneRenderer::create(scenario, 1280, 720);
  auto encoder = JpegEncoder::create();
  std::string jpeg, wire;
  paonav::v1::CameraFrame msg;
  uint64_t k = 0;
  for (auto _ : state) {
    const auto f = renderer->render(scenario.trackingStart() + static_cast<paonav::TimeNs>(k) * 16'666'667, k);
    const GrayView view{f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])};
    if (!encoder->encode(view, paonav::tracker::kDefaultJpegQuality, &jpeg).ok()) state.SkipWithError("encode");
    msg.mutable_data()->swap(jpeg);
    msg.SerializeToString(&wire);
    msg.mutable_data()->swap(jpeg);
    benchmark::DoNotOptimize(wire.data());
    ++k;
  }
  state.counters["fps_one_core"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulatedTrackerFrame)->Name("tracker/sim_frame/1280x720")->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();
#endif

void BM_RawPack(benchmark::State& state) {
  const TestImage& img = testImage();
  const GrayView view{reinterpret_cast<const uint8_t*>(img.pixels.data()), img.width, img.height, img.width};
  std::string out;
  for (auto _ : state) {
    if (!paonav::tracker::encodeRaw(view, &out).ok()) state.SkipWithError("raw failed");
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["Mbit_s_at_60fps"] = static_cast<double>(out.size()) * 8 * 60 / 1e6;
}
BENCHMARK(BM_RawPack)->Name("encode/raw/1280x720")->Unit(benchmark::kMillisecond);

}  // namespace
