// The loop's cost of recording one envelope (RecordingWriter::append: the
// protobuf serialization, the framing with its CRC32C and the queue push;
// the write and fdatasync happen on the writer thread), for the sizes
// paonavd records: an IMU sample or nav state (~0.5 kB) and a JPEG frame
// (~50 kB at 960x540). Figures, not assertions.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "paonav/common/crc32c.h"
#include "paonav/common/recording_writer.h"

namespace {

void appendEnvelopes(benchmark::State& state) {
  const auto dir = std::filesystem::temp_directory_path() / ("paonav-bench-rec-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  paonav::RecordingOptions o;
  o.directory = dir;
  o.keep = 2;
  paonav::v1::RecordEnvelope e;
  e.set_kind(paonav::v1::RECORD_KIND_INPUT);
  e.set_source("tracker");
  e.set_topic("frame");
  e.set_payload(std::string(static_cast<size_t>(state.range(0)), 'x'));
  {
    paonav::RecordingWriter w(o, {});
    for (auto _ : state) {
      e.set_receive_time_ns(e.receive_time_ns() + 1000);
      w.append(e);
    }
    w.flush();
    state.counters["dropped"] = static_cast<double>(w.counters().dropped);
  }
  state.SetBytesProcessed(state.iterations() * state.range(0));
  std::filesystem::remove_all(dir);
}
BENCHMARK(appendEnvelopes)->Arg(512)->Arg(50 << 10)->Arg(500 << 10)->Unit(benchmark::kMicrosecond);

void crc32cOfFrame(benchmark::State& state) {
  const std::string data(static_cast<size_t>(state.range(0)), 'x');
  for (auto _ : state) benchmark::DoNotOptimize(paonav::crc32c(data));
  state.SetBytesProcessed(state.iterations() * state.range(0));
}
BENCHMARK(crc32cOfFrame)->Arg(50 << 10)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
