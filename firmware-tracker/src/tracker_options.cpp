// TrackerOptions from the config file, and their validation.
#include <cstdio>

#include "paonav/common/log.h"
#include "paonav/tracker/tracker_app.h"

namespace paonav::tracker {

Status parseSize(const std::string& text, int* width, int* height) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
    return Error(ErrorCode::kInvalidArgument, "size '" + text + "' is not WIDTHxHEIGHT (e.g. 1280x720)");
  if (w < 16 || h < 16 || w > 8192 || h > 8192)
    return Error(ErrorCode::kOutOfRange, "size '" + text + "' is outside 16..8192 per side");
  if (w % 2 || h % 2) return Error(ErrorCode::kInvalidArgument, "size '" + text + "' must be even (YUV420 sensors)");
  *width = w;
  *height = h;
  return okStatus();
}

Status parseSensorMode(const std::string& text) {
  if (text.empty()) return okStatus();
  int w = 0, h = 0, bits = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%dx%d:%d%c", &w, &h, &bits, &extra) != 3 || w < 16 || h < 16 || w > 16384 ||
      h > 16384 || bits < 8 || bits > 16)
    return Error(ErrorCode::kInvalidArgument,
                 "sensor mode '" + text + "' is not WIDTHxHEIGHT:BITS (e.g. 2304x1296:10), or \"\" for libcamera's choice");
  return okStatus();
}

Result<TrackerOptions> readTrackerConfig(const TomlDocument& doc, TrackerOptions o) {
  ConfigReader r(doc);
  o.deviceId = r.string("device_id", o.deviceId);
  o.camera = r.string("camera.source", o.camera);
  const std::string size = r.string("camera.size", std::to_string(o.source.width) + "x" +
                                                       std::to_string(o.source.height));
  if (Status s = parseSize(size, &o.source.width, &o.source.height); !s.ok()) r.fail("camera.size", s.error().message);
  o.source.fps = r.number("camera.fps", o.source.fps, {1, 240});
  o.source.exposureUs = static_cast<int>(r.integer("camera.exposure_us", o.source.exposureUs, {0, 1'000'000}));
  o.source.analogueGain = r.number("camera.analogue_gain", o.source.analogueGain, {0, 64});
  o.source.bufferCount = static_cast<int>(r.integer("camera.buffer_count", o.source.bufferCount, {2, 32}));
  o.source.autofocus =
      r.string("camera.autofocus", o.source.autofocus, {"manual", "continuous", "auto", "off"});
  o.source.lensPosition = r.number("camera.lens_position", o.source.lensPosition, {0, 32});
  o.source.sensorMode = r.string("camera.sensor_mode", o.source.sensorMode);
  if (Status s = parseSensorMode(o.source.sensorMode); !s.ok()) r.fail("camera.sensor_mode", s.error().message);
  o.source.rowTimeNs = r.number("camera.row_time_ns", o.source.rowTimeNs, {0, 1e6});
  o.source.stallFrames = static_cast<int>(r.integer("camera.stall_frames", o.source.stallFrames, {2, 1000}));
  const std::string enc = r.string("encoding.format", encodingName(o.encoding), {"jpeg", "raw"});
  o.encoding = enc == "raw" ? Encoding::kRaw : Encoding::kJpeg;
  o.jpegQuality = static_cast<int>(r.integer("encoding.jpeg_quality", o.jpegQuality, {1, 100}));
  o.jpegThreads = static_cast<int>(
      r.integer("encoding.jpeg_threads", o.jpegThreads, {1, StripJpegEncoder::kMaxStrips}));
  o.publish = r.string("network.publish", o.publish);
  o.control = r.string("network.control", o.control);
  o.simEpochNs = r.integer("sim.epoch_ns", o.simEpochNs, {0, 9.2e18});
  o.imagesLoop = r.boolean("images.loop", o.imagesLoop);
  o.imagesResize = r.boolean("images.resize", o.imagesResize);
  readSecuritySettings(r, &o.security);
  o.logLevel = r.string("log.level", o.logLevel, {"debug", "info", "warn", "error", "off"});
  PAONAV_TRY(r.finish());
  return o;
}

Status validateOptions(const TrackerOptions& o) {
  const std::string& c = o.camera;
  const bool known = c == "libcamera" || c.rfind("libcamera:", 0) == 0 || c == "sim" || c.rfind("sim:", 0) == 0 ||
                     (c.rfind("images:", 0) == 0 && c.size() > 7);
  if (!known)
    return Error(ErrorCode::kInvalidArgument,
                 "camera '" + c + "' is not libcamera[:ID], sim, sim:SCENARIO_FILE or images:PATH");
  if (!(o.source.fps >= 1 && o.source.fps <= 240)) return Error(ErrorCode::kOutOfRange, "fps must be in 1..240");
  if (o.jpegQuality < 1 || o.jpegQuality > 100) return Error(ErrorCode::kOutOfRange, "JPEG quality must be in 1..100");
  if (o.jpegThreads < 1 || o.jpegThreads > StripJpegEncoder::kMaxStrips)
    return Error(ErrorCode::kOutOfRange,
                 "JPEG threads must be in 1.." + std::to_string(StripJpegEncoder::kMaxStrips));
  if (o.deviceId.empty()) return Error(ErrorCode::kInvalidArgument, "device id must not be empty");
  if (o.simEpochNs < 0) return Error(ErrorCode::kOutOfRange, "sim epoch must not be negative");
  PAONAV_TRY(parseSensorMode(o.source.sensorMode));
  if (o.source.stallFrames < 2) return Error(ErrorCode::kOutOfRange, "camera stall frames must be at least 2");
  if (!(o.source.rowTimeNs >= 0 && o.source.rowTimeNs <= 1e6))
    return Error(ErrorCode::kOutOfRange, "camera row time must be in 0..1e6 ns");
  return okStatus();
}

}  // namespace paonav::tracker
