#include "paonav/tracker/sim/sim_source.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace paonav::tracker::sim {
namespace {

// CPU time of the calling thread, ns: what the renderer costs, apart from
// whatever else the process does.
TimeNs threadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}

}  // namespace

SimSource::SimSource(SceneRenderer renderer, const SourceConfig& config, TimeNs epochNs, const Clock& clock)
    : renderer_(std::move(renderer)), config_(config), epochNs_(epochNs), clock_(clock) {
  // The frame's time is the middle of the exposure of the middle row (the
  // renderer's rolling shutter exposes row v line time * (v - rows / 2)
  // later); the last row is read out as its exposure ends. The line time is
  // given at the native size, whose rows span the same readout.
  const CameraSimModel& cam = renderer_.scenario().spec().camera;
  const double readoutNs = cam.lineTimeUs * 1e3 * cam.intrinsics.height / 2.0;
  readoutDelayNs_ = static_cast<TimeNs>(std::llround(cam.exposureUs * 1e3 / 2.0 + readoutNs));
}

Result<std::unique_ptr<SimSource>> SimSource::create(const Scenario& scenario, const SourceConfig& config,
                                                     TimeNs epochNs, const Clock& clock) {
  if (!(config.fps > 0 && config.fps <= 1000))
    return Error(ErrorCode::kOutOfRange, "fps must be in (0, 1000]");
  PAONAV_ASSIGN_OR_RETURN(SceneRenderer renderer,
                          SceneRenderer::create(scenario, config.width, config.height));
  return std::unique_ptr<SimSource>(new SimSource(std::move(renderer), config, epochNs, clock));
}

TimeNs SimSource::frameTime(uint64_t k) const {
  return static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / config_.fps));
}

Status SimSource::start() {
  // One frame off the timeline builds the renderer's lazy state (noise
  // bank, blurred background) now rather than as a late first frame.
  (void)renderer_.render(0, 0);
  // Join the timeline where it is now: the first frame is the next one to
  // reach memory.
  const TimeNs now = clock_.now() - epochNs_ - readoutDelayNs_;
  nextIndex_ = now <= 0 ? 0 : static_cast<uint64_t>(std::ceil(nsToSec(now) * config_.fps));
  pending_.reset();
  running_ = true;
  return okStatus();
}

void SimSource::renderPending() {
  if (pending_ && pending_->index == nextIndex_) return;
  const uint64_t k = nextIndex_;
  const TimeNs t = frameTime(k);
  const TimeNs cpu0 = threadCpuNs();
  RenderedFrame r = renderer_.render(t, k);
  renderCpuNs_ += threadCpuNs() - cpu0;
  ++rendered_;
  auto image = std::make_shared<cv::Mat>(std::move(r.image));
  Frame f;
  f.data = image->data;
  f.width = image->cols;
  f.height = image->rows;
  f.stride = static_cast<int>(image->step[0]);
  // A scenario clock glitch stamps the frame wrongly; the image is the true one.
  f.captureTimeNs = epochNs_ + t + renderer_.scenario().timestampGlitch(FaultKind::kCameraTimestampGlitch, t);
  f.index = k;
  f.exposureUs = static_cast<uint32_t>(std::lround(r.exposureUs));
  f.analogueGain = static_cast<float>(r.analogueGain);
  f.digitalGain = static_cast<float>(r.digitalGain);
  f.frameDurationUs = static_cast<uint32_t>(std::lround(1e6 / config_.fps));
  f.holder = std::move(image);
  pending_ = std::move(f);
}

Result<std::optional<Frame>> SimSource::next(int timeoutMs) {
  if (!running_) return Error(ErrorCode::kPrecondition, "simulated camera is not started");
  TimeNs now = clock_.now() - epochNs_;
  // Behind by a whole frame or more: skip to the newest frame already in memory.
  if (now >= readyTime(nextIndex_ + 1)) {
    const auto newest = static_cast<uint64_t>(std::floor(nsToSec(now - readoutDelayNs_) * config_.fps));
    if (newest > nextIndex_) {
      dropped_ += newest - nextIndex_;
      nextIndex_ = newest;
    }
  }
  renderPending();
  now = clock_.now() - epochNs_;
  const TimeNs due = readyTime(nextIndex_);
  if (due - now > static_cast<TimeNs>(timeoutMs) * kNsPerMs) {
    clock_.sleepUntil(epochNs_ + now + static_cast<TimeNs>(timeoutMs) * kNsPerMs);
    return std::optional<Frame>();
  }
  if (now > due) ++renderLate_;
  clock_.sleepUntil(epochNs_ + due);
  ++nextIndex_;
  std::optional<Frame> f = std::move(pending_);
  pending_.reset();
  return f;
}

std::vector<std::pair<std::string, uint64_t>> SimSource::counters() const {
  return {{"sim_frames_rendered", rendered_},
          {"sim_render_cpu_ms", static_cast<uint64_t>(renderCpuNs_ / kNsPerMs)},
          {"sim_render_late", renderLate_}};
}

std::string SimSource::describe() const {
  std::ostringstream os;
  os << "simulated camera, scenario '" << renderer_.scenario().spec().name << "', " << config_.width << "x"
     << config_.height << " at " << config_.fps << " fps, frames ready " << nsToMs(readoutDelayNs_)
     << " ms after their capture time (half the exposure + readout)";
  return os.str();
}

}  // namespace paonav::tracker::sim
