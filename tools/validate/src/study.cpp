#include "paonav/validate/study.h"

#include "paonav/common/noise.h"

namespace paonav::validate {

Result<Study> parseStudy(const TomlDocument& doc) {
  Study s;
  ConfigReader r(doc);
  s.name = r.string("name", s.name);
  s.description = r.string("description", "");
  s.reorientations = static_cast<int>(r.integer("reorientations", s.reorientations, {1, 1000}));
  s.reorientMinDeg = r.number("reorient_min_deg", s.reorientMinDeg, {0, 60});
  s.reorientMaxDeg = r.number("reorient_max_deg", s.reorientMaxDeg, {0, 60});
  if (s.reorientMaxDeg < s.reorientMinDeg) r.fail("reorient_max_deg", "is smaller than reorient_min_deg");
  s.calibrationPoses = static_cast<int>(r.integer("calibration_poses", s.calibrationPoses, {3, 200}));
  s.modes = r.strings("modes", s.modes);
  for (const std::string& m : s.modes)
    if (m != "mekf" && m != "paper" && m != "marker-only" && m != "imu-only")
      r.fail("modes", "\"" + m + "\" is not one of: mekf, paper, marker-only, imu-only");
  if (s.modes.empty()) r.fail("modes", "needs at least one mode");
  NoiseModel& n = s.noise;
  n.pixelNoiseSigma = r.number("noise.pixel_noise", n.pixelNoiseSigma, {0, 50});
  n.blurSigmaPx = r.number("noise.blur_sigma_px", n.blurSigmaPx, {0, 10});
  n.imuOrientationNoiseDeg = r.number("noise.imu_orientation_noise_deg", n.imuOrientationNoiseDeg, {0, 10});
  n.imuTiltBiasDeg = r.number("noise.imu_tilt_bias_deg", n.imuTiltBiasDeg, {0, 10});
  n.yawDriftDegPerMin = r.number("noise.yaw_drift_deg_per_min", n.yawDriftDegPerMin, {-60, 60});
  n.imuLatencyMs = r.number("noise.imu_latency_ms", n.imuLatencyMs, {0, 500});
  n.registrationToleranceDeg = r.number("noise.registration_tolerance_deg", n.registrationToleranceDeg, {0, 10});
  n.referenceNoiseDeg = r.number("noise.reference_noise_deg", n.referenceNoiseDeg, {0, 10});
  n.occlusionFraction = r.number("noise.occlusion_fraction", n.occlusionFraction, {0, 1});
  int index = 0;
  for (ConfigReader& c : r.tables("case")) {
    StudyCase sc;
    ++index;
    sc.pelvis = static_cast<int>(c.integer("pelvis", index, {1, 1000}));
    const std::string side = c.string("side", "left", {"left", "right"});
    sc.side = side == "left" ? Side::kLeft : Side::kRight;
    sc.native.inclinationDeg = c.number("native_inclination_deg", sc.native.inclinationDeg, {0, 90});
    sc.native.anteversionDeg = c.number("native_anteversion_deg", sc.native.anteversionDeg, {-45, 60});
    sc.cameraDistanceM = c.number("camera_distance_m", sc.cameraDistanceM, {0.08, 1.0});
    sc.markerSizeM = c.number("marker_size_m", sc.markerSizeM, {0.01, 0.2});
    sc.markerTiltDeg = c.number("marker_tilt_deg", sc.markerTiltDeg, {0, 60});
    sc.seed = static_cast<uint64_t>(c.integer("seed", index, {0, 9e18}));
    sc.name = c.string("name", "P" + std::to_string(sc.pelvis) + " " + (sc.side == Side::kLeft ? "L" : "R"));
    s.cases.push_back(sc);
  }
  PAONAV_TRY(r.finish());
  if (s.cases.empty()) return Error(ErrorCode::kInvalidArgument, doc.source + ": the study has no [[case]]");
  return s;
}

Result<Study> defaultStudy() {
  auto doc = parseToml(defaultStudyToml(), "<built-in paper study>");
  if (!doc) return doc.error();
  return parseStudy(*doc);
}

Result<Study> loadStudy(const std::string& path) {
  if (path.empty()) return defaultStudy();
  auto doc = loadToml(path);
  if (!doc) return doc.error().wrap("study");
  return parseStudy(*doc);
}

Result<Scenario> scenarioForCase(const Study& study, const StudyCase& c) {
  ScenarioSpec s = Scenario::builtIn().spec();
  s.name = study.name + " " + c.name;
  s.seed = c.seed;
  s.marker.sizeM = c.markerSizeM;
  s.plan.side = c.side;
  s.plan.nativeRadiographic = c.native;
  s.camera.pixelNoiseSigma = study.noise.pixelNoiseSigma;
  s.camera.blurSigmaPx = study.noise.blurSigmaPx;
  s.imu.orientationNoiseDeg = study.noise.imuOrientationNoiseDeg;
  s.imu.tiltBiasDeg = study.noise.imuTiltBiasDeg;
  s.imu.yawDriftDegPerMin = study.noise.yawDriftDegPerMin;
  s.imu.latencyMs = study.noise.imuLatencyMs;
  s.motion.reorientations = study.reorientations;
  s.motion.reorientMinDeg = study.reorientMinDeg;
  s.motion.reorientMaxDeg = study.reorientMaxDeg;
  s.motion.calibrationPoses = study.calibrationPoses;
  s.motion.markerDistanceM = c.cameraDistanceM;
  s.motion.markerTiltDeg = c.markerTiltDeg;
  // The registration device's error: a fixed random rotation per case.
  s.qRegistrationError = expQuat(gaussian3(c.seed, kStreamScenarioMotion + 7, 0) *
                                 deg2rad(study.noise.registrationToleranceDeg));
  s.occlusions.clear();
  s.faults.clear();
  auto generated = Scenario::fromSpec(s);
  if (!generated) return generated.error();
  // Occlusions: hide the marker through whole reorientations (move and hold),
  // the given share of them, chosen by the case seed.
  const int hidden = static_cast<int>(std::lround(study.noise.occlusionFraction * study.reorientations));
  if (hidden > 0) {
    std::vector<std::pair<double, int>> order;
    for (int k = 1; k <= study.reorientations; ++k)
      order.emplace_back(uniform01(c.seed, kStreamScenarioMotion + 8, static_cast<uint64_t>(k)), k);
    std::sort(order.begin(), order.end());
    for (int i = 0; i < hidden; ++i) {
      const int k = order[static_cast<size_t>(i)].second;
      const Phase* move = generated->findPhase("reorient-move-" + std::to_string(k));
      const Phase* hold = generated->findPhase("reorient-" + std::to_string(k));
      if (move && hold) s.occlusions.push_back({move->start, hold->end, 1.0});
    }
    return Scenario::fromSpec(s);
  }
  return generated;
}

}  // namespace paonav::validate
