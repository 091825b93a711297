#include "paonav/tracker/sim/sim_source.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace paonav::tracker::sim {

Result<std::unique_ptr<SimSource>> SimSource::create(const Scenario& scenario, const SourceConfig& config,
                                                     TimeNs epochNs, const Clock& clock) {
  if (!(config.fps > 0 && config.fps <= 1000))
    return Error(ErrorCode::kOutOfRange, "fps must be in (0, 1000]");
  PAONAV_ASSIGN_OR_RETURN(SceneRenderer renderer, SceneRenderer::create(scenario, config.width, config.height));
  return std::unique_ptr<SimSource>(new SimSource(std::move(renderer), config, epochNs, clock));
}

TimeNs SimSource::frameTime(uint64_t k) const {
  return static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / config_.fps));
}

Status SimSource::start() {
  // One frame off the timeline builds the renderer's lazy state (noise
  // bank, blurred background) now rather than as a late first frame.
  (void)renderer_.render(0, 0);
  // Join the timeline where it is now: the first frame is the next one due.
  const TimeNs now = clock_.now() - epochNs_;
  nextIndex_ = now <= 0 ? 0 : static_cast<uint64_t>(std::ceil(nsToSec(now) * config_.fps));
  running_ = true;
  return okStatus();
}

Result<std::optional<Frame>> SimSource::next(int timeoutMs) {
  if (!running_) return Error(ErrorCode::kPrecondition, "simulated camera is not started");
  const TimeNs now = clock_.now() - epochNs_;
  // Behind by a whole frame or more: skip to the newest frame already exposed.
  if (now >= frameTime(nextIndex_ + 1)) {
    const auto newest = static_cast<uint64_t>(std::floor(nsToSec(now) * config_.fps));
    if (newest > nextIndex_) {
      dropped_ += newest - nextIndex_;
      nextIndex_ = newest;
    }
  }
  const TimeNs due = frameTime(nextIndex_);
  if (due - now > static_cast<TimeNs>(timeoutMs) * kNsPerMs) {
    clock_.sleepUntil(epochNs_ + now + static_cast<TimeNs>(timeoutMs) * kNsPerMs);
    return std::optional<Frame>();
  }
  clock_.sleepUntil(epochNs_ + due);
  const uint64_t k = nextIndex_++;
  RenderedFrame r = renderer_.render(due, k);
  auto image = std::make_shared<cv::Mat>(std::move(r.image));
  Frame f;
  f.data = image->data;
  f.width = image->cols;
  f.height = image->rows;
  f.stride = static_cast<int>(image->step[0]);
  // A scenario clock glitch stamps the frame wrongly; the image is the true one.
  f.captureTimeNs = epochNs_ + due + renderer_.scenario().timestampGlitch(FaultKind::kCameraTimestampGlitch, due);
  f.index = k;
  f.exposureUs = static_cast<uint32_t>(std::lround(r.exposureUs));
  f.analogueGain = static_cast<float>(r.analogueGain);
  f.digitalGain = static_cast<float>(r.digitalGain);
  f.frameDurationUs = static_cast<uint32_t>(std::lround(1e6 / config_.fps));
  f.holder = std::move(image);
  return std::optional<Frame>(std::move(f));
}

std::string SimSource::describe() const {
  std::ostringstream os;
  os << "simulated camera, scenario '" << renderer_.scenario().spec().name << "', " << config_.width << "x"
     << config_.height << " at " << config_.fps << " fps";
  return os.str();
}

}  // namespace paonav::tracker::sim
