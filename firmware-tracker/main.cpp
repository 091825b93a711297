// paonav-tracker: the tracking unit's firmware. Captures GRAY8 frames (a
// libcamera sensor, the simulated scene, or recorded images), encodes them
// (JPEG or raw) and streams them over ZeroMQ with capture timestamps; answers
// clock probes; reports health once a second.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <iostream>

#include "paonav/common/clock.h"
#include "paonav/common/config.h"
#include "paonav/common/log.h"
#include "paonav/common/signals.h"
#include "paonav/tracker/camera/libcamera_source.h"
#include "paonav/tracker/tracker_app.h"

namespace {

constexpr const char* kDescription = R"(paonav-tracker - tracking-unit camera firmware of paonav.

Streams grayscale frames of the camera on the pelvis to the host (paonavd):
topic "frame" (paonav.v1.CameraFrame) and "health" (paonav.v1.DeviceHealth)
on a ZeroMQ PUB socket; clock probes on a REP control socket. Both are
CURVE-encrypted by default and admit only the host's key: give this tracker's
key pair (--secret-key, from `paonav keygen tracker --dir DIR`) and an
allow-list with paonavd's public key as role host (--allow-list); --plaintext
runs unencrypted (development only). See deploy/SECURITY.md.

Examples:
  paonav-tracker --camera libcamera --fps 60          # the real camera module
  paonav-tracker --camera sim --fps 60 --size 1280x720 # rendered default scenario
  paonav-tracker --camera sim:study.toml --sim-epoch 123456789000
  paonav-tracker --camera images:recording/ --fps 30  # replay captured frames
  paonav-tracker --config /etc/paonav/tracker.toml

Options on the command line override the config file (deploy/config/tracker.toml
documents every key and its default).)";

int fail(const std::string& message) {
  std::fprintf(stderr, "paonav-tracker: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace paonav;
  using namespace paonav::tracker;
  try {
    CLI::App app(kDescription, "paonav-tracker");
    app.get_formatter()->column_width(34);
    std::string camera, size, encoding, publish, control, configFile, deviceId, logLevel;
    double fps = 0;
    int quality = 0;
    int jpegThreads = 0;
    int64_t simEpoch = 0;
    bool version = false;
    bool listCameras = false;
    app.add_option("--camera", camera,
                   "Frame source: libcamera[:ID] (first camera, or that libcamera id), sim (built-in scenario), "
                   "sim:SCENARIO_FILE (TOML) or images:PATH (directory of images or a video file) [libcamera]");
    app.add_option("--size", size, "Frame size WIDTHxHEIGHT [1280x720]");
    app.add_option("--fps", fps, "Frame rate, frames per second [30]")->check(CLI::Range(1.0, 240.0));
    app.add_option("--encoding", encoding, "Wire encoding: jpeg (TurboJPEG, grayscale) or raw (GRAY8) [jpeg]")
        ->check(CLI::IsMember({"jpeg", "raw"}));
    app.add_option("--quality", quality,
                   "JPEG quality 1..100 [" + std::to_string(kDefaultJpegQuality) + "]")
        ->check(CLI::Range(1, 100));
    app.add_option("--jpeg-threads", jpegThreads,
                   "Threads encoding each JPEG frame, one horizontal strip each, joined into one baseline JPEG "
                   "(shorter latency on a multi-core board) [2]")
        ->check(CLI::Range(1, paonav::tracker::StripJpegEncoder::kMaxStrips));
    app.add_option("--publish", publish, "PUB endpoint for frames and health [tcp://*:5550]");
    app.add_option("--control", control, "REP endpoint for clock probes [tcp://*:5552]");
    app.add_option("--config", configFile, "TOML config file (see deploy/config/tracker.toml)");
    app.add_option("--device-id", deviceId, "Device id in every message header [tracker-01]");
    app.add_option("--sim-epoch", simEpoch,
                   "CLOCK_MONOTONIC ns of scenario time zero, shared with the other simulated programs "
                   "(0 or absent: now)")
        ->check(CLI::NonNegativeNumber);
    app.add_option("--log-level", logLevel, "debug, info, warn, error or off [info]")
        ->check(CLI::IsMember({"debug", "info", "warn", "error", "off"}));
    std::string secretKey, allowList;
    bool plaintext = false;
    app.add_option("--secret-key", secretKey, "This tracker's CURVE key pair, NAME.key, mode 0600 (security.secret_key)");
    app.add_option("--allow-list", allowList, "Keys admitted (role host: paonavd) (security.allow_list)");
    app.add_flag("--plaintext", plaintext, "No encryption, no authentication (security.mode = \"plaintext\")");
    app.add_flag("--list-cameras", listCameras, "List the cameras libcamera sees (ids for --camera libcamera:ID) and exit");
    app.add_flag("--version", version, "Print the version and exit");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e);
    }
    if (version) {
      std::printf("paonav-tracker %s (libcamera %s, simulation %s)\n", PAONAV_VERSION,
                  camera::libcameraVersion().c_str(), simulationSupported() ? "yes" : "no");
      return 0;
    }
    log::setProgramName("paonav-tracker");
    if (listCameras) {
      auto cams = camera::listCameras();
      if (!cams.ok()) return fail(cams.error().describe());
      if (cams->empty()) std::printf("no cameras (libcamera %s)\n", camera::libcameraVersion().c_str());
      for (const auto& c : *cams) std::printf("%s\n", c.c_str());
      return 0;
    }

    TrackerOptions options;
    if (!configFile.empty()) {
      auto doc = loadToml(configFile);
      if (!doc.ok()) return fail(doc.error().describe());
      auto read = readTrackerConfig(*doc, options);
      if (!read.ok()) return fail(read.error().describe());
      options = *read;
    }
    if (!camera.empty()) options.camera = camera;
    if (!size.empty())
      if (Status s = parseSize(size, &options.source.width, &options.source.height); !s.ok())
        return fail("--size: " + s.error().message);
    if (app.count("--fps")) options.source.fps = fps;
    if (!encoding.empty()) options.encoding = *parseEncoding(encoding);
    if (app.count("--quality")) options.jpegQuality = quality;
    if (app.count("--jpeg-threads")) options.jpegThreads = jpegThreads;
    if (!publish.empty()) options.publish = publish;
    if (!control.empty()) options.control = control;
    if (!deviceId.empty()) options.deviceId = deviceId;
    if (app.count("--sim-epoch")) options.simEpochNs = simEpoch;
    if (!logLevel.empty()) options.logLevel = logLevel;
    if (plaintext) options.security.mode = LinkSecurityMode::kPlaintext;
    if (!secretKey.empty()) options.security.secretKey = secretKey;
    if (!allowList.empty()) options.security.allowList = allowList;
    log::Level level = log::Level::kInfo;
    log::parseLevel(options.logLevel, &level);
    log::setLevel(level);
    if (Status s = validateOptions(options); !s.ok()) return fail(s.error().message);

    installStopHandlers();
    auto tracker = TrackerApp::create(options, MonotonicClock::instance());
    if (!tracker.ok()) return fail(tracker.error().message);
    if (Status s = (*tracker)->run(); !s.ok()) return fail(s.error().describe());
    return 0;
  } catch (const std::exception& e) {
    return fail(std::string("unexpected error: ") + e.what());
  }
}
