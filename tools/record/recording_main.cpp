// paonav-recording: what is in a paonavd session recording, and its data as
// CSV / JSON / images. See --help.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include <ctime>
#include <iostream>
#include <map>

#include "export.h"
#include "paonav/common/clock.h"
#include "paonav/common/log.h"
#include "recording_set.h"

namespace {

constexpr const char* kAbout = R"(paonav-recording - inspect and export paonavd session recordings

paonavd records every input it receives (camera frames, IMU samples, device
health, button and client commands, clock probes) and every nav state it
publishes, with the host times it used, into <state dir>/recordings
([recording] in paonavd.toml). Each file is self-describing: its header names
the software version, the configuration and the calibration, registration and
t0 in force. A rotated recording is several files with one recording id; name
any of them (or the directory: its newest recording).

  paonav-recording info /var/lib/paonav/recordings
  paonav-recording export REC --nav nav.csv --imu imu.json --frames frames/
  paonav-tracker --camera images:frames/ --fps 30     # play the frames again

The reader checks every record (CRC32C), skips damaged ones and counts them,
and stops cleanly at a torn tail (the write a crash cut short). The exit code
is 0 when the files read without a bad record, 1 when some were skipped,
2 when nothing could be read. Replay the recording with paonav-replay.)";

std::string utc(int64_t s) {
  const std::time_t t = static_cast<std::time_t>(s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

int info(paonav::record::RecordingSet& set) {
  using namespace paonav;
  const auto& h = set.header();
  std::cout << "recording " << std::hex << h.recording_id() << std::dec << ", started " << utc(h.created_unix_s()) << " by "
            << h.created_by() << " (format " << h.format() << ")\n";
  for (const auto& f : set.files())
    std::cout << "  file " << f.path.string() << " (segment " << f.header.segment() << ")\n";
  std::cout << "state at start: calibration " << (h.has_calibration() ? "yes" : "none") << ", registration "
            << (h.has_registration() ? "yes" : "none") << ", t0 " << (h.has_tracking() ? "yes" : "none") << "\n";
  std::map<std::string, uint64_t> kinds;
  v1::RecordEnvelope e;
  TimeNs first = -1, last = -1;
  for (;;) {
    auto more = set.next(&e);
    if (!more.ok()) {
      std::cerr << "paonav-recording: " << more.error().message << "\n";
      return 2;
    }
    if (!*more) break;
    std::string k = v1::RecordKind_Name(e.kind());
    k = k.substr(std::string("RECORD_KIND_").size());
    if (e.kind() == v1::RECORD_KIND_INPUT) k += " " + e.source() + "/" + e.topic();
    ++kinds[k];
    if (first < 0) first = e.receive_time_ns();
    last = std::max(last, e.receive_time_ns());
  }
  std::cout << "span " << (first < 0 ? 0.0 : nsToSec(last - first)) << " s\n";
  for (const auto& [k, n] : kinds) std::cout << "  " << k << ": " << n << "\n";
  std::cout << "read: " << set.summary() << "\n";
  return set.stats().badRecords + set.stats().duplicates > 0 ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace paonav;
  log::setProgramName("paonav-recording");
  CLI::App app{kAbout, "paonav-recording"};
  app.set_version_flag("--version", std::string("paonav-recording ") + PAONAV_VERSION);
  app.require_subcommand(1);
  std::string path;
  auto* infoCmd = app.add_subcommand("info", "summary: files, state at start, records per kind, damage found");
  infoCmd->add_option("RECORDING", path, "a recording file, or a recording directory (its newest recording)")->required();
  record::ExportOptions eo;
  auto* exportCmd = app.add_subcommand("export", "nav states and IMU samples as CSV (or JSON for *.json), frames as images");
  exportCmd->add_option("RECORDING", path, "a recording file, or a recording directory (its newest recording)")->required();
  exportCmd->add_option("--nav", eo.navFile, "nav states to this file (.json: JSON array, else CSV)");
  exportCmd->add_option("--imu", eo.imuFile, "IMU samples to this file (.json: JSON array, else CSV)");
  exportCmd->add_option("--frames", eo.framesDir, "camera frames to this directory (frame-NNNNNN.jpg|pgm, index.csv)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  auto set = record::RecordingSet::open(path);
  if (!set.ok()) {
    std::cerr << "paonav-recording: " << set.error().message << "\n";
    return 2;
  }
  if (infoCmd->parsed()) return info(*set);
  if (eo.navFile.empty() && eo.imuFile.empty() && eo.framesDir.empty()) {
    std::cerr << "paonav-recording export: say what to export: --nav FILE, --imu FILE and/or --frames DIR\n";
    return 2;
  }
  auto n = record::exportRecording(*set, eo);
  if (!n.ok()) {
    std::cerr << "paonav-recording: " << n.error().message << "\n";
    return 2;
  }
  std::cout << "exported " << n->nav << " nav states, " << n->imu << " IMU samples, " << n->frames << " frames";
  if (n->unparsable) std::cout << " (" << n->unparsable << " records did not parse)";
  std::cout << "\nread: " << set->summary() << "\n";
  return set->stats().badRecords + set->stats().duplicates > 0 ? 1 : 0;
}
