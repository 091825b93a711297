// paonav-scenario: look inside a simulation scenario — its phases, the ground
// truth at any time, the camera intrinsics as an OpenCV calibration file —
// and pick a shared timeline epoch. Scripts (the demo, the HIL tests) use it
// to time the workflow and to compare the daemon's output with the truth.

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cstdio>
#include <iostream>

#include "paonav/common/clock.h"
#include "paonav/common/scenario.h"

namespace {

using nlohmann::json;
using namespace paonav;

json poseJson(const Pose& p) {
  return {{"q_wxyz", {p.q.w(), p.q.x(), p.q.y(), p.q.z()}}, {"t_m", {p.t.x(), p.t.y(), p.t.z()}}};
}
json quatJson(const Quat& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }
json anglesJson(const AnglePair& a) { return {{"inclination_deg", a.inclinationDeg}, {"anteversion_deg", a.anteversionDeg}}; }

json phasesJson(const Scenario& sc) {
  json arr = json::array();
  for (const Phase& p : sc.phases())
    arr.push_back({{"name", p.name}, {"kind", phaseKindName(p.kind)}, {"index", p.index},
                   {"start_s", nsToSec(p.start)}, {"end_s", nsToSec(p.end)}});
  const MarkerSpec& m = sc.spec().marker;
  return {{"scenario", sc.spec().name},
          {"marker", {{"dictionary", m.dictionary}, {"id", m.id}, {"size_m", m.sizeM}}},
          {"duration_s", nsToSec(sc.duration())},
          {"tracking_start_s", nsToSec(sc.trackingStart())},
          {"phases", arr}};
}

json truthJson(const Scenario& sc, TimeNs t) {
  const GroundTruth g = sc.truth(t);
  const AcetabularOrientation o = sc.acetabularOrientation(t);
  return {{"t_s", nsToSec(t)},
          {"phase", g.phase ? g.phase->name : ""},
          {"camera_marker", poseJson(g.cameraMarker)},
          {"q_r_i", quatJson(g.qRI)},
          {"q_a_i", quatJson(sc.spec().qAI)},
          {"occluded_fraction", g.occludedFraction},
          {"side", sideName(sc.spec().plan.side)},
          {"radiographic", anglesJson(o.radiographic)},
          {"operative", anglesJson(o.operative)},
          {"anatomic", anglesJson(o.anatomic)}};
}

int writeIntrinsics(const Scenario& sc, const std::string& size, const std::string& out) {
  CameraIntrinsics k = sc.spec().camera.intrinsics;
  if (!size.empty()) {
    int w = 0, h = 0;
    if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192) {
      std::cerr << "paonav-scenario: --size \"" << size << "\" is not WIDTHxHEIGHT (16..8192)\n";
      return 2;
    }
    k = k.scaled(w, h);
  }
  try {
    cv::FileStorage fs(out, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      std::cerr << "paonav-scenario: cannot write " << out << "\n";
      return 1;
    }
    const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    const cv::Mat D = (cv::Mat_<double>(1, 5) << k.dist[0], k.dist[1], k.dist[2], k.dist[3], k.dist[4]);
    fs << "image_width" << k.width << "image_height" << k.height << "camera_matrix" << K
       << "distortion_coefficients" << D << "source" << ("paonav scenario " + sc.spec().name);
  } catch (const cv::Exception& e) {
    std::cerr << "paonav-scenario: cannot write " << out << ": " << e.what() << "\n";
    return 1;
  }
  return 0;
}

void printSummary(const Scenario& sc) {
  const ScenarioSpec& s = sc.spec();
  std::printf("scenario %s (seed %llu): %.1f s\n", s.name.c_str(), static_cast<unsigned long long>(s.seed),
              nsToSec(sc.duration()));
  std::printf("  marker   %s id %d, %.1f mm\n", s.marker.dictionary.c_str(), s.marker.id, s.marker.sizeM * 1000);
  const auto& k = s.camera.intrinsics;
  std::printf("  camera   %dx%d fx %.1f fy %.1f, %.0f fps, noise %.1f, blur %.2f px\n", k.width, k.height, k.fx,
              k.fy, s.camera.fps, s.camera.pixelNoiseSigma, s.camera.blurSigmaPx);
  std::printf("  imu      %.0f Hz, noise %.3f deg, tilt bias %.2f deg, yaw drift %.2f deg/min, latency %.1f ms\n",
              s.imu.rateHz, s.imu.orientationNoiseDeg, s.imu.tiltBiasDeg, s.imu.yawDriftDegPerMin, s.imu.latencyMs);
  std::printf("  plan     %s hip, native RI %.1f / RA %.1f deg\n", sideName(s.plan.side),
              s.plan.nativeRadiographic.inclinationDeg, s.plan.nativeRadiographic.anteversionDeg);
  std::printf("  motion   %d calibration poses, %d reorientations, t0 at %.1f s\n", s.motion.calibrationPoses,
              s.motion.reorientations, nsToSec(sc.trackingStart()));
  for (const Occlusion& o : s.occlusions)
    std::printf("  occluded %.1f .. %.1f s (%.0f %%)\n", nsToSec(o.start), nsToSec(o.end), o.fraction * 100);
  for (const FaultEvent& f : s.faults)
    std::printf("  fault    %s at %.1f s for %.1f s\n", faultKindName(f.kind), nsToSec(f.at), nsToSec(f.duration));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Inspect a paonav simulation scenario: its workflow phases, the ground truth at any\n"
      "time, and its camera intrinsics as an OpenCV calibration file.\n\n"
      "Examples:\n"
      "  paonav-scenario summary\n"
      "  paonav-scenario phases --json --scenario my.toml\n"
      "  paonav-scenario truth --at-s 60 --json\n"
      "  paonav-scenario intrinsics --size 1280x720 --out camera.yaml\n"
      "  paonav-scenario epoch --in-s 3     # CLOCK_MONOTONIC ns 3 s from now, for --sim-epoch",
      "paonav-scenario"};
  app.set_version_flag("--version", std::string("paonav-scenario ") + PAONAV_VERSION);
  std::string scenarioPath;
  app.add_option("--scenario", scenarioPath, "scenario TOML file (default: the built-in scenario)");
  app.require_subcommand(1);

  bool asJson = false;
  auto* summary = app.add_subcommand("summary", "human-readable overview");
  auto* phases = app.add_subcommand("phases", "list the workflow phases with their times");
  phases->add_flag("--json", asJson, "print JSON");
  double atS = 0;
  auto* truth = app.add_subcommand("truth", "ground truth at one scenario time");
  truth->add_option("--at-s", atS, "scenario time, seconds")->required();
  truth->add_flag("--json", asJson, "print JSON");
  std::string size, out;
  auto* intr = app.add_subcommand("intrinsics", "write the camera intrinsics as OpenCV YAML");
  intr->add_option("--size", size, "image size WIDTHxHEIGHT (default: the scenario's native size)");
  intr->add_option("--out", out, "output file (.yaml)")->required();
  double inS = 0;
  auto* epoch = app.add_subcommand("epoch", "print a CLOCK_MONOTONIC time in ns, for --sim-epoch");
  epoch->add_option("--in-s", inS, "seconds from now (default 0)");

  CLI11_PARSE(app, argc, argv);

  if (epoch->parsed()) {
    std::printf("%lld\n", static_cast<long long>(MonotonicClock::instance().now() + secToNs(inS)));
    return 0;
  }
  auto sc = Scenario::load(scenarioPath);
  if (!sc) {
    std::cerr << "paonav-scenario: " << sc.error().message << "\n";
    return 1;
  }
  if (summary->parsed()) printSummary(*sc);
  if (phases->parsed()) {
    if (asJson) {
      std::cout << phasesJson(*sc).dump() << "\n";
    } else {
      for (const Phase& p : sc->phases())
        std::printf("%8.2f %8.2f  %-24s %s\n", nsToSec(p.start), nsToSec(p.end), p.name.c_str(), phaseKindName(p.kind));
    }
  }
  if (truth->parsed()) {
    const nlohmann::json j = truthJson(*sc, secToNs(atS));
    if (asJson) {
      std::cout << j.dump() << "\n";
    } else {
      std::cout << j.dump(2) << "\n";
    }
  }
  if (intr->parsed()) return writeIntrinsics(*sc, size, out);
  return 0;
}
