#include "paonav/tracker/tracker_app.h"

#include <time.h>

#include <algorithm>

#include "paonav/common/log.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/signals.h"
#include "paonav/common/systemd_notify.h"

namespace paonav::tracker {
namespace {
constexpr const char* kLog = "tracker";

// CPU time of the whole process (all threads), ms: the host or an operator
// derives CPU use from two health reports.
uint64_t processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000 + static_cast<uint64_t>(ts.tv_nsec) / 1'000'000;
}
constexpr int kWaitMs = 100;              // frame wait slice: how fast a stop is noticed
constexpr int kMaxConsecutiveErrors = 50; // source errors in a row before giving up
}  // namespace

Result<std::unique_ptr<TrackerApp>> TrackerApp::create(const TrackerOptions& options, const Clock& clock) {
  PAONAV_TRY(validateOptions(options));
  const uint64_t session = newSessionId();
  PAONAV_ASSIGN_OR_RETURN(LinkSecurity security, LinkSecurity::load(options.security, true));
  PAONAV_ASSIGN_OR_RETURN(auto source, createFrameSource(options, clock));
  PAONAV_ASSIGN_OR_RETURN(auto streamer, FrameStreamer::bind(options.publish, options.deviceId, session, clock, security));
  PAONAV_ASSIGN_OR_RETURN(auto control, ControlServer::bind(options.control, options.deviceId, session, clock, security));
  if (security.curve()) {
    PAONAV_LOG(kInfo, kLog) << "frames and control CURVE-encrypted as \"" << security.own().id << "\", admitting "
                            << security.allowed().size() << " allow-listed key(s) of role host";
  } else {
    PAONAV_LOG(kWarn, kLog) << "plaintext links (security.mode = plaintext): anyone on the network can read the frames";
  }
  PAONAV_ASSIGN_OR_RETURN(auto jpeg, StripJpegEncoder::create(options.jpegThreads));
  return std::unique_ptr<TrackerApp>(new TrackerApp(options, clock, std::move(source), std::move(streamer),
                                                    std::move(control), std::move(jpeg)));
}

Status TrackerApp::processFrame(Frame frame, TimeNs readyNs) {
  ++captured_;
  const GrayView view{frame.data, frame.width, frame.height, frame.stride};
  const TimeNs t0 = clock_.now();
  Status encoded = options_.encoding == Encoding::kJpeg
                       ? jpeg_.encode(view, options_.jpegQuality, &buffer_)
                       : encodeRaw(view, &buffer_);
  const TimeNs t1 = clock_.now();
  // The pixels are no longer needed: give a camera buffer back at once.
  Frame meta = frame;
  meta.holder.reset();
  meta.data = nullptr;
  frame.holder.reset();
  if (!encoded.ok()) {
    ++encodeErrors_;
    lastError_ = encoded.error().describe();
    PAONAV_LOG(kWarn, kLog) << "frame " << meta.index << " not encoded: " << lastError_;
    return okStatus();
  }
  const auto encodeUs = static_cast<uint32_t>((t1 - t0) / 1000);
  if (options_.encoding == Encoding::kJpeg) {
    encodeUsSum_ += encodeUs;
    ++encodeCount_;
  }
  return streamer_.publishFrame(meta, readyNs, options_.encoding, options_.jpegQuality, std::move(buffer_),
                                options_.encoding == Encoding::kJpeg ? encodeUs : 0);
}

void TrackerApp::maybePublishHealth(bool force) {
  const TimeNs now = clock_.now();
  if (!force && now - lastHealthNs_ < kNsPerSec) return;
  const double dt = std::max(nsToSec(now - lastHealthNs_), 1e-3);
  const uint64_t frames = streamer_.framesPublished();
  const double rate = static_cast<double>(frames - lastHealthFrames_) / dt;
  v1::DeviceHealth h;
  const bool stalled = frames == lastHealthFrames_;
  h.set_level(stalled ? v1::HEALTH_LEVEL_FAULT
                      : (rate < 0.9 * options_.source.fps || !lastError_.empty() ? v1::HEALTH_LEVEL_DEGRADED
                                                                                 : v1::HEALTH_LEVEL_OK));
  h.set_state(stalled ? "no frames" : "streaming");
  h.set_message(lastError_);
  h.set_uptime_s(nsToSec(now - startNs_));
  h.set_rate_hz(rate);
  h.set_encode_time_us(encodeCount_ ? encodeUsSum_ / static_cast<double>(encodeCount_) : 0.0);
  h.set_version(PAONAV_VERSION);
  auto& c = *h.mutable_counters();
  c["frames_captured"] = captured_;
  c["frames_published"] = frames;
  c["frames_dropped"] = source_->dropped();
  c["frames_dropped_socket"] = streamer_.droppedBySocket();
  c["encode_errors"] = encodeErrors_;
  c["source_errors"] = sourceErrors_;
  c["control_requests"] = control_->requests();
  c["control_errors"] = control_->errors();
  c["cpu_time_ms"] = processCpuMs();
  for (const auto& [name, value] : source_->counters()) c[name] = value;
  if (Status s = streamer_.publishHealth(&h); !s.ok()) {
    PAONAV_LOG(kWarn, kLog) << s.error().describe();
  }
  PAONAV_LOG(kDebug, kLog) << "health: " << rate << " fps, encode " << h.encode_time_us() << " us, dropped "
                           << source_->dropped();
  lastHealthNs_ = now;
  lastHealthFrames_ = frames;
  encodeUsSum_ = 0;
  encodeCount_ = 0;
  lastError_.clear();
}

Status TrackerApp::run() {
  PAONAV_TRY(source_->start());
  control_->start();
  startNs_ = lastHealthNs_ = clock_.now();
  PAONAV_LOG(kInfo, kLog) << "streaming " << source_->describe() << " as " << encodingName(options_.encoding)
                          << (options_.encoding == Encoding::kJpeg ? " q" + std::to_string(options_.jpegQuality) : "")
                          << " on " << streamer_.endpoint() << ", control on " << control_->endpoint();
  SystemdNotifier systemd;
  systemd.ready("streaming " + source_->describe() + " on " + streamer_.endpoint());
  Status result = okStatus();
  int consecutiveErrors = 0;
  while (!stopRequested()) {
    systemd.watchdog(clock_.now());  // the frame wait is at most kWaitMs
    auto next = source_->next(kWaitMs);
    if (!next.ok()) {
      if (source_->finished()) {
        PAONAV_LOG(kInfo, kLog) << next.error().message;
        break;
      }
      ++sourceErrors_;
      lastError_ = next.error().describe();
      PAONAV_LOG(kWarn, kLog) << "capture: " << lastError_;
      if (++consecutiveErrors >= kMaxConsecutiveErrors) {
        result = next.error().wrap("camera keeps failing");
        break;
      }
      maybePublishHealth();
      continue;
    }
    consecutiveErrors = 0;
    if (next->has_value()) {
      if (Status s = processFrame(std::move(**next), clock_.now()); !s.ok()) {
        result = s;
        break;
      }
    }
    maybePublishHealth();
  }
  systemd.stopping();
  maybePublishHealth(true);
  control_->stop();
  source_->stop();
  PAONAV_LOG(kInfo, kLog) << "stopped after " << streamer_.framesPublished() << " frames ("
                          << source_->dropped() << " skipped by the source)";
  return result;
}

}  // namespace paonav::tracker
