// host/frame/<size>: the whole per-frame host path, as paonavd runs it for
// each camera frame while tracking: JPEG decode -> detection (IMU-predicted
// ROI, full frame when lost) -> IPPE pose with the IMU choosing -> fusion
// update -> fused estimate at the frame time -> Murray angles -> NavState
// with the frame's detection -> serialised and published on a ZeroMQ PUB
// socket with a subscriber connected (its I/O thread's CPU is counted).
// host/imu_sample/<size>: what one IMU sample costs the host: buffer it,
// estimate at its time, angles, publish (paonavd publishes per IMU sample).
// Not in here: the workflow state machine and the link checks (a few
// microseconds, no image work), CURVE encryption of the nav message.
//
// The frames: the built-in scenario's camera at 30 cm, the fragment rocking
// +-4 degrees at 1 Hz (25 deg/s at its fastest), 60 frames per period at
// 60 fps, encoded once at the tracker's default quality; the IMU at 100 Hz
// on the same motion, consistent with a known calibration.

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bench_support.h"
#include "detection_frames.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/scenario.h"
#include "paonav/common/transport.h"
#include "paonav/daemon/jpeg_decoder.h"
#include "paonav/daemon/nav_detection.h"
#include "paonav/host/pipeline.h"
#include "paonav/host/tracking/tracking_reference.h"
#include "paonav/tracker/encoder.h"
#include "paonav/tracker/sim/scene_renderer.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::bench {
namespace {

constexpr int kFramesPerPeriod = 60;
constexpr TimeNs kFramePeriod = kNsPerSec / 60;
constexpr TimeNs kImuPeriod = kNsPerSec / 100;

struct Motion {
  Quat qCR = expQuat(Vec3(0.3, -1.2, 0.4));
  Quat qAI = expQuat(Vec3(-0.2, 0.1, 2.0));
  Quat base = Quat(rotX(kPi)) * Quat(rotX(deg2rad(10.0)));
  // Periodic with period 1 s, so the 60 rendered frames repeat seamlessly.
  Quat qCA(TimeNs t) const {
    const double a = deg2rad(4.0) * std::sin(2 * kPi * nsToSec(t));
    return (base * expQuat(Vec3(0.6, 0.8, 0.0) * a)).normalized();
  }
  Quat qRI(TimeNs t) const { return (qCR.conjugate() * qCA(t) * qAI).normalized(); }
};

class HostPath {
 public:
  static std::unique_ptr<HostPath> create(SizeCase size, std::string* error);

  // One frame k (its capture time k * 16.7 ms) with the IMU samples before it.
  bool frame(uint64_t k);
  // One IMU sample at the next 10 ms step, then the nav state it triggers.
  void imu();
  double roiRate() const { return frames_ ? static_cast<double>(roi_) / frames_ : 0.0; }
  double fusedRate() const { return frames_ ? static_cast<double>(fused_) / frames_ : 0.0; }
  size_t jpegBytes() const { return jpegs_.front().size(); }
  uint64_t received() const { return received_; }

 private:
  HostPath() = default;
  void pushImuUntil(TimeNs t);
  void publish(TimeNs t);
  void drain();

  Motion motion_;
  std::vector<std::string> jpegs_;
  std::unique_ptr<host::Pipeline> pipeline_;
  std::optional<host::TrackingReference> reference_;
  daemon::JpegDecoder decoder_;
  daemon::GrayImage image_;
  std::optional<Publisher> pub_;
  std::optional<Subscriber> sub_;
  v1::NavState nav_;
  v1::NavDetection detection_;
  v1::Header frameHeader_;
  TimeNs nextImu_ = 0;
  uint64_t frames_ = 0, roi_ = 0, fused_ = 0, received_ = 0, navSeq_ = 0;
};

std::unique_ptr<HostPath> HostPath::create(SizeCase size, std::string* error) {
  std::unique_ptr<HostPath> p(new HostPath());
  const Scenario sc = Scenario::builtIn();
  auto renderer = tracker::sim::SceneRenderer::create(sc, size.width, size.height);
  auto encoder = tracker::JpegEncoder::create();
  if (!renderer.ok() || !encoder.ok()) {
    *error = "renderer or encoder: " + (!renderer.ok() ? renderer.error().describe() : encoder.error().describe());
    return nullptr;
  }
  const auto options = renderer->nominalOptions();
  for (int k = 0; k < kFramesPerPeriod; ++k) {
    const TimeNs t = k * kFramePeriod;
    const auto f = renderer->render(Pose{p->motion_.qCA(t), Vec3(0.01, -0.005, 0.30)}, options, static_cast<uint64_t>(k));
    std::string jpeg;
    const tracker::GrayView view{f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step[0])};
    if (!encoder->encode(view, tracker::kDefaultJpegQuality, &jpeg).ok()) {
      *error = "JPEG encode failed";
      return nullptr;
    }
    p->jpegs_.push_back(std::move(jpeg));
  }
  host::PipelineOptions o;
  o.intrinsics = renderer->intrinsics();
  o.dictionary = sc.spec().marker.dictionary;
  o.markerId = sc.spec().marker.id;
  o.markerSizeM = sc.spec().marker.sizeM;
  auto pipeline = host::Pipeline::create(o);
  if (!pipeline.ok()) {
    *error = pipeline.error().describe();
    return nullptr;
  }
  p->pipeline_ = std::move(pipeline).value();
  (void)p->pipeline_->setCalibration(p->motion_.qAI);
  auto ref = host::TrackingReference::create(expQuat(Vec3(0.1, 0.4, -0.2)), p->motion_.qRI(0), p->motion_.qAI,
                                             p->motion_.qCA(0), host::HipPlan{});
  if (!ref.ok()) {
    *error = ref.error().describe();
    return nullptr;
  }
  p->reference_ = *ref;
  auto pub = Publisher::bind("tcp://127.0.0.1:*");
  if (!pub.ok()) {
    *error = pub.error().describe();
    return nullptr;
  }
  p->pub_.emplace(std::move(pub).value());
  auto sub = Subscriber::connect({p->pub_->endpoint()}, {"nav"});
  if (!sub.ok()) {
    *error = sub.error().describe();
    return nullptr;
  }
  p->sub_.emplace(std::move(sub).value());
  p->frameHeader_.set_device_id("tracker-bench");
  p->nextImu_ = kFramePeriod;  // the first frame at 1 frame period, samples from before it
  return p;
}

void HostPath::pushImuUntil(TimeNs t) {
  for (; nextImu_ <= t; nextImu_ += kImuPeriod) {
    host::ImuMeasurement m;
    m.t = nextImu_;
    m.qRI = motion_.qRI(nextImu_);
    m.calibSys = m.calibGyro = m.calibAccel = 3;
    (void)pipeline_->addImu(m);
  }
}

bool HostPath::frame(uint64_t k) {
  const TimeNs t = static_cast<TimeNs>(k + 1) * kFramePeriod;
  pushImuUntil(t);
  if (!decoder_.decode(jpegs_[k % jpegs_.size()], &image_).ok()) return false;
  host::FrameInput in;
  in.t = t;
  in.image = {image_.pixels.data(), image_.width, image_.height, image_.stride};
  auto r = pipeline_->addFrame(in);
  if (!r.ok()) return false;
  ++frames_;
  roi_ += r->found && r->mode == host::DetectionMode::kRoi;
  fused_ += r->fused;
  frameHeader_.set_sequence(k);
  frameHeader_.set_capture_time_ns(t);
  detection_ = daemon::navDetection(frameHeader_, t, *r, pipeline_->options().intrinsics, pipeline_->options().markerSizeM);
  publish(t);
  return true;
}

void HostPath::imu() {
  const TimeNs t = nextImu_;
  pushImuUntil(t);
  publish(t);
}

void HostPath::publish(TimeNs t) {
  const host::NavEstimate e = pipeline_->estimate(t);
  nav_.Clear();
  nav_.mutable_header()->set_device_id("paonavd-bench");
  nav_.mutable_header()->set_sequence(++navSeq_);
  nav_.mutable_header()->set_capture_time_ns(t);
  nav_.set_mode(e.optical ? v1::NAV_MODE_TRACKING_OPTICAL : v1::NAV_MODE_TRACKING_IMU_ONLY);
  nav_.set_live(e.valid);
  if (e.valid) {
    if (auto a = reference_->angles(e.qCA); a.ok()) {
      auto set = [](const AnglePair& p, v1::AcetabularAngles* out) {
        out->set_inclination_deg(p.inclinationDeg);
        out->set_anteversion_deg(p.anteversionDeg);
      };
      set(a->radiographic, nav_.mutable_current()->mutable_radiographic());
      set(a->operative, nav_.mutable_current()->mutable_operative());
      set(a->anatomic, nav_.mutable_current()->mutable_anatomic());
    }
    toProto(reference_->fragmentRotationP(e.qCA), nav_.mutable_fragment_rotation_p());
    toProto(reference_->axisP(e.qCA), nav_.mutable_acetabular_axis_p());
  }
  nav_.mutable_quality()->set_orientation_sigma_deg(e.sigmaDeg);
  nav_.mutable_quality()->set_innovation_nis(e.lastNis);
  *nav_.mutable_detection() = detection_;
  (void)pub_->publish("nav", nav_);
  drain();
}

void HostPath::drain() {
  for (;;) {
    auto m = sub_->receive(0);
    if (!m.ok() || !*m) return;
    ++received_;
  }
}

std::unique_ptr<HostPath> makePath(benchmark::State& state, SizeCase size) {
  std::string error;
  auto p = HostPath::create(size, &error);
  if (!p) state.SkipWithError(error.c_str());
  return p;
}

void runFrames(benchmark::State& state, const std::string& name, SizeCase size) {
  auto path = makePath(state, size);
  if (!path) return;
  uint64_t k = 0;
  for (; k < kFramesPerPeriod; ++k) path->frame(k);  // warm: the marker found, the filter converged
  LoopTimer timer(state, name);
  for (auto _ : state)
    if (!path->frame(k++)) state.SkipWithError("a frame was refused");
  timer.finish();
  state.counters["roi_rate"] = path->roiRate();
  state.counters["fused_rate"] = path->fusedRate();
  state.counters["jpeg_bytes"] = static_cast<double>(path->jpegBytes());
  state.counters["nav_received"] = static_cast<double>(path->received());
}

void runImu(benchmark::State& state, const std::string& name, SizeCase size) {
  auto path = makePath(state, size);
  if (!path) return;
  for (uint64_t k = 0; k < kFramesPerPeriod; ++k) path->frame(k);
  LoopTimer timer(state, name);
  for (auto _ : state) path->imu();
  timer.finish();
}

const bool registered = [] {
  for (const SizeCase& s : kSizes) {
    const std::string frame = "host/frame/" + sizeName(s.width, s.height);
    benchmark::RegisterBenchmark(frame.c_str(), [frame, s](benchmark::State& st) { runFrames(st, frame, s); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  const std::string imu = "host/imu_sample/1280x720";
  benchmark::RegisterBenchmark(imu.c_str(), [imu](benchmark::State& st) { runImu(st, imu, {1280, 720}); })
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  return true;
}();

}  // namespace
}  // namespace paonav::bench
