// paonav-latency: the loopback system (the real paonav-tracker, paonav-marker
// and paonavd on simulated devices over CURVE-encrypted TCP on 127.0.0.1) at
// 60 fps 1280x720 JPEG, through the workflow to tracking, then measured in
// three windows of --seconds each:
//   one_client   this tool's subscriber is paonavd's only nav client;
//   two_clients  a second nav subscriber added (another key, role watch);
//   web          paonav-web added, with a page's WebSocket open on it (it
//                also subscribes to the tracker's frames, as the display does).
// Per window: latencies (latency_stats.h), where capture_to_publish goes stage
// by stage (stage_breakdown.h, from paonavd's session recording), frames
// dropped at each stage from the tracker's and paonavd's health counters, and
// the CPU of each process from /proc/PID/stat, as a fraction of one core.
// It runs the programs of this build tree; they are not installed with it.

#include <sys/types.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <thread>

#include "latency_stats.h"
#include "page_client.h"
#include "recording_set.h"
#include "stage_breakdown.h"
#include "paonav/common/clock.h"
#include "paonav/common/curve_keys.h"
#include "paonav/common/transport.h"
#include "paonav/testing/loopback_system.h"

namespace paonav::latency {
namespace {

const char* kDescription =
    "Measures end-to-end latency, drops and CPU of the whole system on loopback: paonav-tracker\n"
    "(simulated camera), paonav-marker (simulated BNO055) and paonavd from this build tree, CURVE on\n"
    "every link, driven through calibration and registration to tracking (about 30 s), then three\n"
    "windows of --seconds: paonavd with one nav client (this tool), with a second nav client, and with\n"
    "paonav-web and a page connected. Latencies are from the messages' own timestamps:\n"
    "  capture_to_publish  frame capture (tracker clock, offset applied) -> first nav state with it\n"
    "  imu_to_publish      IMU sample capture -> the nav state it triggered\n"
    "  capture_to_client   frame capture -> that nav state received here\n"
    "capture_to_publish by stage (stage_*, from paonavd's session recording):\n"
    "  camera     capture -> the tracker has the frame (rest of the exposure, readout; the\n"
    "             simulated camera's model: half its exposure, global shutter)\n"
    "  tracker    -> frame published (JPEG encode, serialise)\n"
    "  transport  -> paonavd's loop has it (CURVE, TCP, wake-up)\n"
    "  paonavd    -> nav state published (parse, checks, decode, detect, fuse, publish)\n"
    "Drops: frames the camera source skipped, the tracker socket refused, lost in transport\n"
    "(sequence gaps), superseded in paonavd (a newer frame was waiting), stale or rejected.\n"
    "CPU: utime+stime per process over the window / its length (1.0 = one core); the tracker's\n"
    "per-frame CPU also without the simulated camera's rendering (not a cost of the product).\n"
    "Example: paonav-latency --seconds 10 --json > latency.json";

// The newest health report a device publishes on its data socket.
class HealthWatch {
 public:
  HealthWatch(Subscriber sub) : sub_(std::move(sub)), thread_([this] { loop(); }) {}
  ~HealthWatch() {
    stop_ = true;
    thread_.join();
  }
  std::optional<v1::DeviceHealth> latest() const {
    std::lock_guard lock(mutex_);
    return latest_;
  }

 private:
  void loop() {
    while (!stop_) {
      auto m = sub_.receive(50);
      if (!m.ok() || !*m || (*m)->topic != "health") continue;
      v1::DeviceHealth h;
      if (!h.ParseFromString((*m)->payload)) continue;
      std::lock_guard lock(mutex_);
      latest_ = std::move(h);
    }
  }
  Subscriber sub_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::optional<v1::DeviceHealth> latest_;
  std::thread thread_;
};

// A second nav client: receives and parses everything, as a display would.
class ExtraClient {
 public:
  explicit ExtraClient(Subscriber sub) : sub_(std::move(sub)), thread_([this] { loop(); }) {}
  ~ExtraClient() {
    stop_ = true;
    thread_.join();
  }
  uint64_t received() const { return received_.load(); }

 private:
  void loop() {
    v1::NavState n;
    while (!stop_) {
      auto m = sub_.receive(50);
      if (m.ok() && *m && n.ParseFromString((*m)->payload)) ++received_;
    }
  }
  Subscriber sub_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> received_{0};
  std::thread thread_;
};

Result<std::unique_ptr<HealthWatch>> watchTracker(const hil::LoopbackSystem& sys) {
  SocketOptions o;
  if (sys.curve()) {
    // The display's key: the tracker admits it (role host). Subscribed to
    // "health" only, so the publisher sends it no frames.
    PAONAV_ASSIGN_OR_RETURN(KeyPairFile own, readSecretKeyFile(sys.keyDir() + "/web.key"));
    PAONAV_ASSIGN_OR_RETURN(AllowedKey server, readPublicKeyFile(sys.keyDir() + "/tracker.pub"));
    o.curve = own.keys;
    o.curve->serverKey = server.publicKey;
  }
  PAONAV_ASSIGN_OR_RETURN(Subscriber sub, Subscriber::connect({sys.trackerPublishEndpoint()}, {"health"}, o));
  return std::make_unique<HealthWatch>(std::move(sub));
}

struct Snapshot {
  TimeNs t = 0;
  std::map<std::string, std::optional<double>> cpuS;
  std::optional<v1::DeviceHealth> daemon, tracker;
};

std::map<std::string, pid_t> pids(hil::LoopbackSystem& sys) {
  std::map<std::string, pid_t> p{{"paonavd", sys.daemon().pid()},
                                 {"tracker", sys.tracker().pid()},
                                 {"marker", sys.marker().pid()},
                                 {"clients", ::getpid()}};
  if (sys.web()) p["web"] = sys.web()->pid();
  return p;
}

Snapshot snapshot(hil::LoopbackSystem& sys, const HealthWatch& tracker) {
  Snapshot s;
  s.t = MonotonicClock::instance().now();
  for (const auto& [name, pid] : pids(sys)) s.cpuS[name] = processCpuSeconds(pid);
  s.daemon = sys.daemonHealth();
  s.tracker = tracker.latest();
  return s;
}

void putPercentiles(nlohmann::json& j, const std::string& key, const std::vector<double>& v) {
  const Percentiles p = percentiles(v);
  j[key + "_p50_ms"] = p.p50;
  j[key + "_p95_ms"] = p.p95;
  j[key + "_p99_ms"] = p.p99;
  j[key + "_max_ms"] = p.max;
  j[key + "_count"] = p.count;
}

struct Window {
  TimeNs from = 0, to = 0;
};

nlohmann::json measure(hil::LoopbackSystem& sys, const HealthWatch& tracker, double seconds, Window* window) {
  sys.clearNav();
  const Snapshot a = snapshot(sys, tracker);
  MonotonicClock::instance().sleepUntil(a.t + secToNs(seconds));
  const Snapshot b = snapshot(sys, tracker);
  *window = {a.t, b.t};
  const FrameLatencies l = frameLatencies(sys.navBetween(a.t, b.t));
  nlohmann::json j;
  j["seconds"] = nsToSec(b.t - a.t);
  putPercentiles(j, "capture_to_publish", l.captureToPublishMs);
  putPercentiles(j, "imu_to_publish", l.imuToPublishMs);
  putPercentiles(j, "capture_to_client", l.captureToClientMs);
  putPercentiles(j, "frame_processing", l.processingMs);
  j["nav_states"] = l.navStates;
  j["frames_in_nav"] = l.framesInNav;
  j["frames_sequence_span"] = l.framesInNav ? l.lastSequence - l.firstSequence + 1 : 0;
  const double wall = nsToSec(b.t - a.t);
  for (const auto& [name, cpu] : b.cpuS) {
    const auto before = a.cpuS.find(name);
    if (cpu && before != a.cpuS.end() && before->second) j["cpu_" + name + "_cores"] = (*cpu - *before->second) / wall;
  }
  // A counter's growth over the window; 0 when the report lacks it.
  const auto grew = [](const std::map<std::string, double>& d, const char* k) { return d.count(k) ? d.at(k) : 0.0; };
  if (a.tracker && b.tracker) {
    const auto d = counterDelta(*a.tracker, *b.tracker);
    auto get = [&](const char* k) { return grew(d, k); };
    j["tracker_frames_captured"] = get("frames_captured");
    j["tracker_frames_published"] = get("frames_published");
    j["dropped_by_camera_source"] = get("frames_dropped");
    j["dropped_by_tracker_socket"] = get("frames_dropped_socket");
    if (get("frames_published") > 0) {
      j["tracker_cpu_ms_per_frame"] = get("cpu_time_ms") / get("frames_published");
      // The simulated camera's rendering runs in the tracker's process; a
      // real camera does not cost it.
      if (get("sim_frames_rendered") > 0) {
        j["tracker_sim_render_cpu_ms_per_frame"] = get("sim_render_cpu_ms") / get("sim_frames_rendered");
        j["tracker_cpu_ms_per_frame_without_sim"] =
            (get("cpu_time_ms") - get("sim_render_cpu_ms")) / get("frames_published");
      }
    }
    j["sim_render_late"] = get("sim_render_late");
  }
  if (a.daemon && b.daemon) {
    const auto d = counterDelta(*a.daemon, *b.daemon);
    auto get = [&](const char* k) { return grew(d, k); };
    j["dropped_in_transport"] = get("tracker_dropped");
    j["dropped_superseded_in_paonavd"] = get("frames_superseded");
    j["dropped_stale_in_paonavd"] = get("frames_stale");
    j["rejected_by_paonavd"] = get("frames_rejected");
    j["frames_processed"] = get("frames_processed");
    j["imu_received"] = get("imu_received");
    j["imu_dropped_in_transport"] = get("marker_dropped");
    j["nav_published"] = get("nav_published");
  }
  return j;
}

// Adds the per-stage latencies of each window, read from paonavd's recording.
Status addStages(const hil::LoopbackSystem& sys, const std::vector<std::pair<std::string, Window>>& windows,
                 nlohmann::json* out) {
  PAONAV_ASSIGN_OR_RETURN(record::RecordingSet set, record::RecordingSet::open(sys.workDir() + "/state/recordings"));
  StageBreakdown breakdown;
  v1::RecordEnvelope e;
  for (;;) {
    PAONAV_ASSIGN_OR_RETURN(bool more, set.next(&e));
    if (!more) break;
    breakdown.add(e);
  }
  for (const auto& [name, w] : windows) {
    const StageLatencies s = breakdown.between(w.from, w.to);
    nlohmann::json& j = (*out)[name];
    putPercentiles(j, "stage_camera", s.cameraMs);
    putPercentiles(j, "stage_tracker", s.trackerMs);
    putPercentiles(j, "stage_tracker_encode", s.encodeMs);
    putPercentiles(j, "stage_transport", s.transportMs);
    putPercentiles(j, "stage_paonavd", s.paonavdMs);
    j["stage_frames"] = s.frames;
    j["stage_frames_without_ready_time"] = s.framesWithoutReady;
  }
  return okStatus();
}

void printWindow(const std::string& name, const nlohmann::json& j) {
  std::printf("\n%s (%.1f s, %llu nav states, %llu frames in nav):\n", name.c_str(), j.value("seconds", 0.0),
              static_cast<unsigned long long>(j.value("nav_states", 0)),
              static_cast<unsigned long long>(j.value("frames_in_nav", 0)));
  for (const char* k : {"capture_to_publish", "imu_to_publish", "capture_to_client", "frame_processing"}) {
    const std::string key(k);
    std::printf("  %-20s p50 %6.2f  p95 %6.2f  p99 %6.2f  max %6.2f ms  (n=%llu)\n", k, j.value(key + "_p50_ms", 0.0),
                j.value(key + "_p95_ms", 0.0), j.value(key + "_p99_ms", 0.0), j.value(key + "_max_ms", 0.0),
                static_cast<unsigned long long>(j.value(key + "_count", 0)));
  }
  if (j.value("stage_frames", 0) > 0) {
    std::printf("  by stage, p50 / p99 ms:");
    for (const char* k : {"camera", "tracker", "transport", "paonavd"}) {
      const std::string key = std::string("stage_") + k;
      std::printf(" %s %.2f / %.2f%s", k, j.value(key + "_p50_ms", 0.0), j.value(key + "_p99_ms", 0.0),
                  std::string(k) == "paonavd" ? "" : ",");
    }
    std::printf(" (tracker: encode %.2f)\n", j.value("stage_tracker_encode_p50_ms", 0.0));
  }
  std::printf("  frames: tracker published %.0f; dropped: camera source %.0f, tracker socket %.0f, transport %.0f, "
              "superseded in paonavd %.0f, stale %.0f, rejected %.0f; processed %.0f\n",
              j.value("tracker_frames_published", 0.0), j.value("dropped_by_camera_source", 0.0),
              j.value("dropped_by_tracker_socket", 0.0), j.value("dropped_in_transport", 0.0),
              j.value("dropped_superseded_in_paonavd", 0.0), j.value("dropped_stale_in_paonavd", 0.0),
              j.value("rejected_by_paonavd", 0.0), j.value("frames_processed", 0.0));
  if (j.value("sim_render_late", 0.0) > 0)
    std::printf("  simulated camera: %.0f frames rendered after their ready time (the machine was busy): their\n"
                "  lateness is in the camera stage\n",
                j.value("sim_render_late", 0.0));
  std::printf("  CPU (cores):");
  for (const char* p : {"paonavd", "tracker", "marker", "web", "clients"})
    if (j.contains(std::string("cpu_") + p + "_cores"))
      std::printf(" %s %.3f", p, j[std::string("cpu_") + p + "_cores"].get<double>());
  if (j.contains("tracker_cpu_ms_per_frame"))
    std::printf("; tracker %.2f ms CPU per frame", j["tracker_cpu_ms_per_frame"].get<double>());
  if (j.contains("tracker_cpu_ms_per_frame_without_sim"))
    std::printf(" (%.2f without the simulated camera's %.2f ms render)",
                j["tracker_cpu_ms_per_frame_without_sim"].get<double>(),
                j["tracker_sim_render_cpu_ms_per_frame"].get<double>());
  std::printf("\n");
}

int run(double seconds, bool json, int fps, const std::string& size, double exposureUs, int jpegThreads) {
  // Tracking long enough for the three windows and their settling time.
  hil::ShortWorkflow w;
  w.name = "latency";
  w.seed = 17;
  w.reorientHoldS = 2.0;
  w.reorientations = static_cast<int>(std::ceil((3 * seconds + 12.0) / 3.0)) + 1;
  // The camera stage is half the exposure (the capture time is its middle):
  // the exposure is the camera's setting, given here to see its share.
  if (exposureUs > 0) w.tables = "[camera]\nexposure_us = " + std::to_string(exposureUs) + "\n";
  hil::HilOptions o;
  o.name = "latency";
  o.scenarioToml = hil::scenarioToml(w);
  o.size = size;
  o.fps = fps;
  if (jpegThreads > 0) o.trackerArgs = {"--jpeg-threads", std::to_string(jpegThreads)};
  std::fprintf(stderr, "paonav-latency: starting the loopback system (%s, %d fps, JPEG, CURVE)\n", size.c_str(), fps);
  auto sys = hil::LoopbackSystem::start(o);
  if (!sys.ok()) {
    std::fprintf(stderr, "paonav-latency: %s\n", sys.error().describe().c_str());
    return 1;
  }
  hil::LoopbackSystem& s = **sys;
  std::fprintf(stderr, "paonav-latency: calibration, registration, tracking (scenario time %.0f s)\n",
               nsToSec(s.scenario().trackingStart()));
  if (auto wf = s.runWorkflowToTracking(); !wf.ok()) {
    std::fprintf(stderr, "paonav-latency: the workflow failed: %s\n%s\n", wf.error().describe().c_str(),
                 s.logs().c_str());
    return 1;
  }
  auto tracker = watchTracker(s);
  if (!tracker.ok()) {
    std::fprintf(stderr, "paonav-latency: tracker health: %s\n", tracker.error().describe().c_str());
    return 1;
  }
  const auto settle = [&](double sec) {
    MonotonicClock::instance().sleepUntil(MonotonicClock::instance().now() + secToNs(sec));
  };
  settle(1.5);  // the first health reports of the watcher
  nlohmann::json out;
  out["size"] = size;
  out["fps"] = fps;
  out["exposure_us"] = s.scenario().spec().camera.exposureUs;
  if (jpegThreads > 0) out["tracker_jpeg_threads"] = jpegThreads;
  double load[3] = {0, 0, 0};
  if (::getloadavg(load, 3) == 3) out["load_average_1min_at_start"] = load[0];
  std::vector<std::pair<std::string, Window>> windows(3);
  std::fprintf(stderr, "paonav-latency: window one_client (%.0f s)\n", seconds);
  windows[0].first = "one_client";
  out["one_client"] = measure(s, **tracker, seconds, &windows[0].second);

  auto watch = s.clientOptions("hil-watch");
  auto second = watch.ok() ? Subscriber::connect({s.navEndpoint()}, {"nav"}, *watch) : Result<Subscriber>(watch.error());
  if (!second.ok()) {
    std::fprintf(stderr, "paonav-latency: second client: %s\n", second.error().describe().c_str());
    return 1;
  }
  auto extra = std::make_unique<ExtraClient>(std::move(second).value());
  settle(1.0);
  std::fprintf(stderr, "paonav-latency: window two_clients (%.0f s)\n", seconds);
  windows[1].first = "two_clients";
  out["two_clients"] = measure(s, **tracker, seconds, &windows[1].second);
  out["two_clients"]["second_client_received"] = extra->received();

  if (Status st = s.startWeb(); !st.ok()) {
    std::fprintf(stderr, "paonav-latency: %s\n", st.error().describe().c_str());
    return 1;
  }
  auto page = PageClient::connect(s.webPort());
  if (!page.ok()) {
    std::fprintf(stderr, "paonav-latency: page: %s\n", page.error().describe().c_str());
    return 1;
  }
  settle(2.0);
  std::fprintf(stderr, "paonav-latency: window web (%.0f s)\n", seconds);
  const uint64_t text0 = (*page)->textMessages(), bin0 = (*page)->binaryMessages();
  windows[2].first = "web";
  out["web"] = measure(s, **tracker, seconds, &windows[2].second);
  out["web"]["page_nav_messages"] = (*page)->textMessages() - text0;
  out["web"]["page_images"] = (*page)->binaryMessages() - bin0;
  if (::getloadavg(load, 3) == 3) out["load_average_1min_at_end"] = load[0];
  // The recording writer writes within milliseconds of a record; the last
  // frames of the window need their nav states too.
  settle(0.5);
  if (Status st = addStages(s, windows, &out); !st.ok())
    std::fprintf(stderr, "paonav-latency: no per-stage figures: %s\n", st.error().describe().c_str());

  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("paonav-latency: %s at %d fps, exposure %.0f us, JPEG, CURVE on every link; load average %.2f -> %.2f\n",
                size.c_str(), fps, out.value("exposure_us", 0.0), out.value("load_average_1min_at_start", 0.0),
                out.value("load_average_1min_at_end", 0.0));
    printWindow("one nav client", out["one_client"]);
    printWindow("two nav clients", out["two_clients"]);
    printWindow("two nav clients + paonav-web with a page", out["web"]);
    std::printf("  page received %llu nav messages and %llu images\n",
                static_cast<unsigned long long>(out["web"].value("page_nav_messages", 0)),
                static_cast<unsigned long long>(out["web"].value("page_images", 0)));
  }
  return 0;
}

}  // namespace
}  // namespace paonav::latency

int main(int argc, char** argv) {
  CLI::App app(paonav::latency::kDescription, "paonav-latency");
  app.get_formatter()->column_width(30);
  double seconds = 10.0;
  bool json = false;
  int fps = 60;
  std::string size = "1280x720";
  app.add_option("--seconds", seconds, "length of each of the three windows, s [10]")->check(CLI::Range(2.0, 600.0));
  app.add_flag("--json", json, "print one JSON object (keys such as one_client.capture_to_publish_p50_ms)");
  app.add_option("--fps", fps, "camera frame rate [60]")->check(CLI::Range(1, 120));
  app.add_option("--size", size, "camera frame size WxH [1280x720]");
  double exposureUs = 0;
  app.add_option("--exposure-us", exposureUs,
                 "the simulated camera's exposure, us (its frames are handed over half of it after their capture "
                 "time) [the scenario's: 8000]")
      ->check(CLI::Range(100.0, 16000.0));
  int jpegThreads = 0;
  app.add_option("--jpeg-threads", jpegThreads, "paonav-tracker --jpeg-threads: threads encoding each frame [its default]")
      ->check(CLI::Range(1, 8));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return paonav::latency::run(seconds, json, fps, size, exposureUs, jpegThreads);
}
