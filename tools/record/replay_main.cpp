// paonav-replay: a paonavd session recording through the host core again.
// See --help.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include <iostream>
#include <optional>

#include "paonav/common/log.h"
#include "paonav/common/transport.h"
#include "replay.h"

namespace {

constexpr const char* kAbout = R"(paonav-replay - feed a recorded operation through paonavd's host core again

Reads a recording (paonav-recording info shows one), builds the processing
paonavd ran (the configuration, intrinsics, calibration, registration and t0
named in the recording's header) without any socket, and hands it every
recorded input (frames, IMU samples, device health, commands, clock probes,
timer firings) at the host time the live loop used. The host core uses no
wall clock, no threads and no unordered iteration, so the nav states come out
exactly as recorded: the replay compares each one with its recorded twin and
says IDENTICAL (exit 0) or DIFFERENT (exit 1, with the first difference).

Another configuration on the same data: --fusion paper, or any option with
--set SECTION.KEY=VALUE (repeatable, the keys of paonavd.toml); the replay
then prints how far its output is from the recording (mode changes, largest
and RMS angle differences) and exits 0.

  paonav-replay /var/lib/paonav/recordings
  paonav-replay REC --fusion paper
  paonav-replay REC --set fusion.gate_chi2=9.0 --set input.stale_timeout_ms=250
  paonav-replay REC --realtime --publish tcp://127.0.0.1:5560   # paonav --plaintext watch, paonav-web --plaintext

As fast as the machine can by default; --realtime sleeps to the recorded
times. --publish sends each replayed nav state on the "nav" topic (plaintext:
for a desk, not for the theatre network). 3D Slicer cannot watch a replay:
it reads paonavd's OpenIGTLink server, which a replay does not run.)";

}  // namespace

int main(int argc, char** argv) {
  using namespace paonav;
  log::setProgramName("paonav-replay");
  CLI::App app{kAbout, "paonav-replay"};
  app.set_version_flag("--version", std::string("paonav-replay ") + PAONAV_VERSION);
  record::ReplayOptions o;
  std::string fusion, publish, logLevel = "warn";
  app.add_option("RECORDING", o.recording, "a recording file, or a recording directory (its newest recording)")->required();
  app.add_option("--fusion", fusion, "run another filter: mekf | paper | marker-only | imu-only (fusion.filter)");
  app.add_option("--set", o.set, "change a recorded option, SECTION.KEY=VALUE (TOML value), repeatable");
  app.add_flag("--realtime", o.realtime, "replay at the recorded pace instead of as fast as possible");
  app.add_option("--publish", publish, "publish the replayed nav states on this endpoint, e.g. tcp://127.0.0.1:5560");
  app.add_option("--work-dir", o.workDir, "scratch directory for the replay's state and audit files (default: under /tmp)");
  app.add_option("--log-level", logLevel, "debug | info | warn | error (the host core's own log lines)")
      ->check(CLI::IsMember({"debug", "info", "warn", "error", "off"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  log::Level level;
  log::parseLevel(logLevel, &level);
  log::setLevel(level);
  if (!fusion.empty()) o.set.push_back("fusion.filter=\"" + fusion + "\"");
  std::optional<Publisher> pub;
  if (!publish.empty()) {
    auto p = Publisher::bind(publish);
    if (!p.ok()) {
      std::cerr << "paonav-replay: --publish " << publish << ": " << p.error().message << "\n";
      return 2;
    }
    pub.emplace(std::move(*p));
    std::cerr << "paonav-replay: publishing nav on " << pub->endpoint() << "\n";
    o.onNav = [&](const v1::NavState& n) { (void)pub->publish("nav", n); };
  }
  auto r = record::runReplay(o);
  if (!r.ok()) {
    std::cerr << "paonav-replay: " << r.error().message << "\n";
    return 2;
  }
  std::cout << record::describe(*r);
  return r->configChanged || r->identicalRun() ? 0 : 1;
}
