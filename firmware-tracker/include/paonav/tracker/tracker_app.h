#pragma once
// paonav-tracker's program logic, apart from argument parsing: options (with
// the config file's keys), the frame source factory and the capture ->
// encode -> publish loop with its once-a-second health.

#include <memory>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/config.h"
#include "paonav/common/link_security.h"
#include "paonav/tracker/control_server.h"
#include "paonav/tracker/encoder.h"
#include "paonav/tracker/frame_source.h"
#include "paonav/tracker/streamer.h"
#include "paonav/tracker/strip_encoder.h"

namespace paonav::tracker {

struct TrackerOptions {
  // libcamera[:ID] | sim | sim:SCENARIO_FILE | images:PATH. The firmware's
  // default is its hardware; the simulation is always asked for explicitly.
  std::string camera = "libcamera";
  SourceConfig source;
  Encoding encoding = Encoding::kJpeg;
  int jpegQuality = kDefaultJpegQuality;
  // Threads encoding each frame, one horizontal strip each (strip_encoder.h):
  // the encode is on the latency path, and the boards have four cores.
  int jpegThreads = 2;
  std::string publish = "tcp://*:5550";
  std::string control = "tcp://*:5552";
  std::string deviceId = "tracker-01";
  TimeNs simEpochNs = 0;       // CLOCK_MONOTONIC of scenario time 0; 0 = now
  bool imagesLoop = false;
  bool imagesResize = false;
  std::string logLevel = "info";
  // [security]: the tracker's key pair and the allow-list naming the host
  // key(s) (role host) its frame and control sockets admit.
  SecuritySettings security;
};

// Reads the config file's keys over `base` (see deploy/config/tracker.toml);
// errors name the file and key, unknown keys are errors.
Result<TrackerOptions> readTrackerConfig(const TomlDocument& doc, TrackerOptions base = {});
// "1280x720" -> width, height (16..8192 each).
Status parseSize(const std::string& text, int* width, int* height);
// "" or "WIDTHxHEIGHT:BITS" (a sensor mode for libcamera's sensorConfig).
Status parseSensorMode(const std::string& text);
// Checks the combination (ranges, the camera spec's form).
Status validateOptions(const TrackerOptions& o);

// Builds the source named by options.camera.
Result<std::unique_ptr<FrameSource>> createFrameSource(const TrackerOptions& options, const Clock& clock);
// Whether this build has the simulated camera and image replay (OpenCV).
bool simulationSupported();

class TrackerApp {
 public:
  static Result<std::unique_ptr<TrackerApp>> create(const TrackerOptions& options, const Clock& clock);
  // Streams until stopRequested() (SIGTERM/SIGINT) or the source finishes;
  // an error only for a fault that stops streaming.
  Status run();

  const std::string& publishEndpoint() const { return streamer_.endpoint(); }
  const std::string& controlEndpoint() const { return control_->endpoint(); }

 private:
  TrackerApp(TrackerOptions o, const Clock& clock, std::unique_ptr<FrameSource> source, FrameStreamer streamer,
             std::unique_ptr<ControlServer> control, StripJpegEncoder jpeg)
      : options_(std::move(o)), clock_(clock), source_(std::move(source)), streamer_(std::move(streamer)),
        control_(std::move(control)), jpeg_(std::move(jpeg)) {}
  // readyNs: when the source handed the frame over.
  Status processFrame(Frame frame, TimeNs readyNs);
  void maybePublishHealth(bool force = false);

  TrackerOptions options_;
  const Clock& clock_;
  std::unique_ptr<FrameSource> source_;
  FrameStreamer streamer_;
  std::unique_ptr<ControlServer> control_;
  StripJpegEncoder jpeg_;
  std::string buffer_;
  TimeNs startNs_ = 0;
  // Health accounting since the last report.
  TimeNs lastHealthNs_ = 0;
  uint64_t lastHealthFrames_ = 0;
  double encodeUsSum_ = 0;
  uint64_t encodeCount_ = 0;
  uint64_t captured_ = 0;
  uint64_t encodeErrors_ = 0;
  uint64_t sourceErrors_ = 0;
  std::string lastError_;
};

}  // namespace paonav::tracker
