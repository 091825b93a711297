// paonavd: the host navigation service. See --help.
// CLI11 trips GCC 12's -Wnull-dereference inside std::string (a false positive).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include <atomic>
#include <iostream>

#include "paonav/common/log.h"
#include "paonav/common/signals.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/daemon.h"

namespace {

constexpr const char* kAbout = R"(paonavd - paonav host navigation service

Subscribes to the tracking unit (camera frames) and the augmented marker (IMU,
health, button), aligns their clocks (probe/echo on their control sockets),
detects the marker, fuses camera and IMU, runs the surgical workflow
(calibrate -> register APP -> track) and publishes the navigation state.

  publishes  "nav" (paonav.v1.NavState, at the IMU rate) and "health" (1 Hz)  on tcp://*:5560
  answers    paonav.v1.Command -> paonav.v1.CommandReply                      on tcp://*:5561
  remembers  calibration (per marker id), APP registration, t0 reference      in --state-dir

Drive it with the `paonav` CLI (paonav status | watch | calibrate | register | track).
Under systemd it is Type=notify with a watchdog (deploy/systemd/paonavd.service).
Every option lives in the TOML config (deploy/config/paonavd.toml lists them with
their defaults); the flags below override it.)";

}  // namespace

int main(int argc, char** argv) {
  using namespace paonav;
  log::setProgramName("paonavd");
  CLI::App app{kAbout, "paonavd"};
  app.set_version_flag("--version", std::string("paonavd ") + PAONAV_VERSION);
  std::string configPath, stateDir, logLevel = "info", intrinsics, tracker, marker, nav, command, fusion;
  int markerId = -1;
  double staleMs = 0;
  app.add_option("-c,--config", configPath, "TOML configuration file")->check(CLI::ExistingFile);
  app.add_option("--state-dir", stateDir, "directory for calibration, registration and the t0 reference (state.dir)");
  app.add_option("--log-level", logLevel, "debug | info | warn | error")->check(CLI::IsMember({"debug", "info", "warn", "error", "off"}));
  app.add_option("--intrinsics", intrinsics, "OpenCV YAML camera intrinsics (camera.intrinsics)");
  app.add_option("--tracker", tracker, "tracker frame endpoint (tracker.endpoint), e.g. tcp://tracker.local:5550");
  app.add_option("--marker", marker, "marker IMU endpoint (marker.endpoint), e.g. tcp://marker.local:5551");
  std::string trackerControl, markerControl;
  app.add_option("--tracker-control", trackerControl, "tracker control endpoint for clock probes (tracker.control); \"\" disables");
  app.add_option("--marker-control", markerControl, "marker control endpoint for clock probes (marker.control); \"\" disables");
  app.add_option("--nav", nav, "nav/health PUB endpoint to bind (publish.nav)");
  app.add_option("--command", command, "command REP endpoint to bind (publish.command)");
  app.add_option("--marker-id", markerId, "ArUco id of the tracked marker (marker_spec.id)");
  app.add_option("--fusion", fusion, "mekf | paper | marker-only | imu-only (fusion.filter)");
  app.add_option("--stale-timeout-ms", staleMs, "no input for this long = STALE (input.stale_timeout_ms)");
  bool timestamps = false;
  app.add_flag("--timestamps", timestamps, "prefix log lines with a monotonic time (terminals; journald adds its own)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  log::Level level;
  log::parseLevel(logLevel, &level);
  log::setLevel(level);
  log::setTimestamps(timestamps);

  auto cfg = configPath.empty() ? daemon::readDaemonConfig(emptyToml()) : daemon::loadDaemonConfig(configPath);
  if (!cfg.ok()) {
    std::cerr << "paonavd: " << cfg.error().message << "\n";
    return 2;
  }
  daemon::DaemonConfig c = *cfg;
  if (!stateDir.empty()) c.stateDir = stateDir;
  if (!intrinsics.empty()) c.intrinsicsFile = intrinsics;
  if (!tracker.empty()) c.tracker.data = tracker;
  if (!marker.empty()) c.marker.data = marker;
  if (app.count("--tracker-control")) c.tracker.control = trackerControl;
  if (app.count("--marker-control")) c.marker.control = markerControl;
  if (!nav.empty()) c.navEndpoint = nav;
  if (!command.empty()) c.commandEndpoint = command;
  if (markerId >= 0) c.markerId = markerId;
  if (!fusion.empty()) c.fusion = fusion;
  if (staleMs > 0) c.staleTimeoutMs = staleMs;

  installStopHandlers();
  try {
    auto d = daemon::Daemon::create(c);
    if (!d.ok()) {
      std::cerr << "paonavd: " << d.error().message << "\n";
      return 1;
    }
    if (auto st = (*d)->run(); !st.ok()) {
      std::cerr << "paonavd: " << st.error().describe() << "\n";
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "paonavd: internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
