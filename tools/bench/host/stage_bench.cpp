// The host's per-frame stages one at a time, on the frames of
// detection_frames.h:
//   decode/jpeg/<size>          TurboJPEG decode of the tracker's JPEG (default
//                               quality) into the daemon's reused buffer;
//   pose/ippe/<size>/<distance> IPPE with both solutions and the IMU picking
//                               (estimatePlanarPose, prediction 1 degree off);
//   fuse/<filter>/imu_step      one IMU sample: propagate the filter 10 ms;
//   fuse/<filter>/marker_update one marker update at the next frame (60 fps),
//                               including the propagation to its time.
// The filters run on a consistent synthetic motion (15 deg/s about a fixed
// axis), so every update passes the gates as it does while tracking.

#include <cmath>
#include <string>

#include "bench_support.h"
#include "detection_frames.h"
#include "paonav/daemon/jpeg_decoder.h"
#include "paonav/host/fusion/orientation_filter.h"
#include "paonav/host/pose/planar_pose.h"
#include "paonav/tracker/encoder.h"

namespace paonav::bench {
namespace {

std::string cm(double d) { return std::to_string(static_cast<int>(std::lround(d * 100))) + "cm"; }

void runDecode(benchmark::State& state, const std::string& name, SizeCase size) {
  const FrameSet& set = detectionFrames(size.width, size.height, 0.30);
  auto encoder = tracker::JpegEncoder::create().value();
  const cv::Mat& img = set.frames.front().image;
  std::string jpeg;
  const tracker::GrayView view{img.data, img.cols, img.rows, static_cast<int>(img.step[0])};
  if (!encoder.encode(view, tracker::kDefaultJpegQuality, &jpeg).ok()) {
    state.SkipWithError("JPEG encode failed");
    return;
  }
  daemon::JpegDecoder decoder;
  daemon::GrayImage out;
  LoopTimer timer(state, name);
  for (auto _ : state) {
    if (!decoder.decode(jpeg, &out).ok()) state.SkipWithError("JPEG decode failed");
    benchmark::DoNotOptimize(out.pixels.data());
  }
  timer.finish();
  state.counters["jpeg_bytes"] = static_cast<double>(jpeg.size());
}

void runPose(benchmark::State& state, const std::string& name, SizeCase size, double distanceM) {
  const FrameSet& set = detectionFrames(size.width, size.height, distanceM);
  size_t i = 0;
  int ok = 0, tried = 0;
  LoopTimer timer(state, name);
  for (auto _ : state) {
    const DetectionFrame& f = set.frames[i++ % set.frames.size()];
    const Quat predicted = (f.cameraMarker.q * expQuat(Vec3(deg2rad(1.0), 0, 0))).normalized();
    auto r = host::estimatePlanarPose(f.truth, set.markerSizeM, set.intrinsics, predicted);
    ok += r.ok();
    ++tried;
    benchmark::DoNotOptimize(r);
  }
  timer.finish();
  state.counters["solved"] = tried ? static_cast<double>(ok) / tried : 0.0;
}

// R_C_A = R_C_R R_R_I R_A_I^T with fixed R_C_R, R_A_I and R_R_I turning.
struct Motion {
  Quat qCR = expQuat(Vec3(0.3, -1.2, 0.4));
  Quat qAI = expQuat(Vec3(-0.2, 0.1, 2.0));
  Vec3 omega = Vec3(0.6, 0.8, 0.0) * deg2rad(15.0);  // rad/s
  Quat qRI(TimeNs t) const { return (expQuat(Vec3(0.1, 0.2, 0.3)) * expQuat(omega * nsToSec(t))).normalized(); }
  Quat qCA(TimeNs t) const { return (qCR * qRI(t) * qAI.conjugate()).normalized(); }
};

void runFilter(benchmark::State& state, const std::string& name, host::FusionKind kind, bool markerUpdate) {
  host::FusionOptions o;
  o.kind = kind;
  auto filter = host::makeOrientationFilter(o);
  const Motion m;
  (void)filter->setCalibration(m.qAI);
  TimeNs t = kNsPerSec;
  (void)filter->propagate(t, m.qRI(t));
  (void)filter->update({t, m.qCA(t), 0.0});
  const TimeNs step = markerUpdate ? 16'666'667 : 10'000'000;
  uint64_t accepted = 0, updates = 0;
  LoopTimer timer(state, name);
  for (auto _ : state) {
    t += step;
    (void)filter->propagate(t, m.qRI(t));
    if (markerUpdate) {
      auto u = filter->update({t, m.qCA(t), 0.0});
      accepted += u.ok() && u->accepted;
      ++updates;
    }
  }
  timer.finish();
  if (markerUpdate) state.counters["accepted"] = updates ? static_cast<double>(accepted) / updates : 0.0;
}

const bool registered = [] {
  for (const SizeCase& s : kSizes) {
    const std::string name = "decode/jpeg/" + sizeName(s.width, s.height);
    benchmark::RegisterBenchmark(name.c_str(), [name, s](benchmark::State& st) { runDecode(st, name, s); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  for (const SizeCase& s : kSizes)
    for (const double d : kDistancesM) {
      const std::string name = "pose/ippe/" + sizeName(s.width, s.height) + "/" + cm(d);
      benchmark::RegisterBenchmark(name.c_str(), [name, s, d](benchmark::State& st) { runPose(st, name, s, d); })
          ->Unit(benchmark::kMicrosecond)
          ->UseRealTime();
    }
  for (const auto kind : {host::FusionKind::kMekf, host::FusionKind::kPaper, host::FusionKind::kMarkerOnly,
                          host::FusionKind::kImuOnly})
    for (const bool update : {false, true}) {
      const std::string name =
          std::string("fuse/") + host::fusionKindName(kind) + (update ? "/marker_update" : "/imu_step");
      benchmark::RegisterBenchmark(name.c_str(),
                                   [name, kind, update](benchmark::State& st) { runFilter(st, name, kind, update); })
          ->Unit(benchmark::kMicrosecond)
          ->UseRealTime();
    }
  return true;
}();

}  // namespace
}  // namespace paonav::bench
