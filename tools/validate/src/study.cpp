#include "paonav/validate/study.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "paonav/common/noise.h"

namespace paonav::validate {
namespace {
constexpr double kGravityMps2 = 9.80665;
}  // namespace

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
    if (auto spec = parseModeSpec(m); !spec) r.fail("modes", spec.error().message);
  if (s.modes.empty()) r.fail("modes", "needs at least one mode");
  NoiseModel& n = s.noise;
  n.pixelNoiseSigma = r.number("noise.pixel_noise", n.pixelNoiseSigma, {0, 50});
  n.blurSigmaPx = r.number("noise.blur_sigma_px", n.blurSigmaPx, {0, 10});
  n.jpegQuality = static_cast<int>(r.integer("noise.jpeg_quality", n.jpegQuality, {0, 100}));
  n.lineTimeUs = r.number("noise.line_time_us", n.lineTimeUs, {0, 1000});
  n.motionBlur = r.boolean("noise.motion_blur", n.motionBlur);
  n.exposureUs = r.number("noise.exposure_us", n.exposureUs, {10, 100000});
  n.intrinsicsFocalRel = r.number("noise.intrinsics_focal_rel", n.intrinsicsFocalRel, {0, 0.2});
  n.intrinsicsCentrePx = r.number("noise.intrinsics_centre_px", n.intrinsicsCentrePx, {0, 100});
  n.intrinsicsDistortion = r.number("noise.intrinsics_distortion", n.intrinsicsDistortion, {0, 0.5});
  n.printScaleRel = r.number("noise.print_scale_rel", n.printScaleRel, {0, 0.1});
  n.cornerErrorMm = r.number("noise.corner_error_mm", n.cornerErrorMm, {0, 5});
  n.flatnessMm = r.number("noise.flatness_mm", n.flatnessMm, {0, 5});
  n.imuOrientationNoiseDeg = r.number("noise.imu_orientation_noise_deg", n.imuOrientationNoiseDeg, {0, 10});
  n.imuTiltBiasDeg = r.number("noise.imu_tilt_bias_deg", n.imuTiltBiasDeg, {0, 10});
  n.gyroScaleError = r.number("noise.gyro_scale_error", n.gyroScaleError, {0, 0.2});
  n.yawDriftDegPerMin = r.number("noise.yaw_drift_deg_per_min", n.yawDriftDegPerMin, {0, 60});
  n.imuLatencyMs = r.number("noise.imu_latency_ms", n.imuLatencyMs, {0, 500});
  n.imuRateThresholdDps = r.number("noise.imu_rate_threshold_dps", n.imuRateThresholdDps, {0, 100});
  n.bno055Registers = r.boolean("noise.bno055_registers", n.bno055Registers);
  n.clockOffsetErrorMs = r.number("noise.clock_offset_error_ms", n.clockOffsetErrorMs, {0, 100});
  n.waitBeforeT0S = r.number("noise.wait_before_t0_s", n.waitBeforeT0S, {0, 7200});
  n.pelvisMotionDeg = r.number("noise.pelvis_motion_deg", n.pelvisMotionDeg, {0, 20});
  n.registrationToleranceDeg = r.number("noise.registration_tolerance_deg", n.registrationToleranceDeg, {0, 10});
  n.referenceRegistrationDeg = r.number("noise.reference_registration_deg", n.referenceRegistrationDeg, {0, 10});
  n.referenceNoiseDeg = r.number("noise.reference_noise_deg", n.referenceNoiseDeg, {0, 10});
  n.occlusionFraction = r.number("noise.occlusion_fraction", n.occlusionFraction, {0, 1});
  n.occlusionRun = static_cast<int>(r.integer("noise.occlusion_run", n.occlusionRun, {1, 1000}));
  n.nativeAxisErrorDeg = r.number("noise.native_axis_error_deg", n.nativeAxisErrorDeg, {0, 20});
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

namespace {

// One occlusion over reorientations first..last (moves and holds).
Occlusion hideReorientations(const Scenario& sc, int first, int last) {
  const Phase* move = sc.findPhase("reorient-move-" + std::to_string(first));
  const Phase* hold = sc.findPhase("reorient-" + std::to_string(last));
  return {move->start, hold->end, 1.0};
}

}  // namespace

Result<std::vector<Occlusion>> occlusionsForCase(const Study& study, const StudyCase& c, const Scenario& sc) {
  const int n = study.reorientations;
  const int hidden = static_cast<int>(std::lround(study.noise.occlusionFraction * n));
  const int run = study.noise.occlusionRun;
  std::vector<Occlusion> out;
  if (hidden <= 0) return out;
  if (run == 1) {
    // Any `hidden` reorientations, chosen by the case seed.
    std::vector<std::pair<double, int>> order;
    for (int k = 1; k <= n; ++k)
      order.emplace_back(uniform01(c.seed, kStreamScenarioMotion + 8, static_cast<uint64_t>(k)), k);
    std::sort(order.begin(), order.end());
    for (int i = 0; i < hidden; ++i) out.push_back(hideReorientations(sc, order[i].second, order[i].second));
    return out;
  }
  // Stretches of `run` reorientations (the last one shorter when `hidden` is
  // not a multiple), each in its own gap between visible reorientations: the
  // IMU carries a whole stretch, and the marker is seen between stretches.
  const int stretches = (hidden + run - 1) / run;
  const int visible = n - hidden;
  if (stretches > visible + 1)
    return Error(ErrorCode::kInvalidArgument,
                 "noise.occlusion_run = " + std::to_string(run) + " with occlusion_fraction = " +
                     std::to_string(study.noise.occlusionFraction) + " makes " + std::to_string(stretches) +
                     " hidden stretches but only " + std::to_string(visible) +
                     " visible reorientations to separate them: raise occlusion_run or lower the fraction");
  std::vector<std::pair<double, int>> gaps;
  for (int g = 0; g <= visible; ++g)
    gaps.emplace_back(uniform01(c.seed, kStreamScenarioMotion + 8, 1000 + static_cast<uint64_t>(g)), g);
  std::sort(gaps.begin(), gaps.end());
  std::vector<bool> chosen(static_cast<size_t>(visible) + 1, false);
  for (int i = 0; i < stretches; ++i) chosen[static_cast<size_t>(gaps[static_cast<size_t>(i)].second)] = true;
  int k = 1, left = hidden;
  for (int g = 0; g <= visible; ++g) {
    if (chosen[static_cast<size_t>(g)]) {
      const int len = std::min(run, left);
      out.push_back(hideReorientations(sc, k, k + len - 1));
      k += len;
      left -= len;
    }
    ++k;  // the visible reorientation after gap g
  }
  return out;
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
  s.imu.latencyMs = study.noise.imuLatencyMs;
  s.imu.slowRotationThresholdDps = study.noise.imuRateThresholdDps;
  const NoiseModel& n = study.noise;
  // Per-case draws (streams kStreamScenarioMotion + 10.. are the study's own).
  const uint64_t draw = kStreamScenarioMotion + 10;
  s.imu.yawDriftDegPerMin = n.yawDriftDegPerMin * gaussian(c.seed, draw, 2);
  s.imu.gyroScaleError = n.gyroScaleError * gaussian(c.seed, draw, 0);
  s.camera.lineTimeUs = n.lineTimeUs;
  s.camera.motionBlur = n.motionBlur;
  s.camera.exposureUs = n.exposureUs;
  s.marker.printScale = 1.0 + n.printScaleRel * gaussian(c.seed, draw, 1);
  for (size_t i = 0; i < 4; ++i) {
    const Vec3 g = gaussian3(c.seed, draw + 1, i);
    s.marker.cornerErrorM[i] = Vec3(g.x() * n.cornerErrorMm, g.y() * n.cornerErrorMm, g.z() * n.flatnessMm) / 1000.0;
  }
  s.motion.waitBeforeT0S = n.waitBeforeT0S;
  s.motion.pelvisMotionDeg = n.pelvisMotionDeg;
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
  // The occlusions need the phases' times: generate, then hide.
  PAONAV_ASSIGN_OR_RETURN(s.occlusions, occlusionsForCase(study, c, *generated));
  if (s.occlusions.empty()) return generated;
  return Scenario::fromSpec(s);
}

CaseErrors drawCaseErrors(const Study& study, const StudyCase& c, const CameraIntrinsics& native) {
  const NoiseModel& n = study.noise;
  const uint64_t draw = kStreamScenarioMotion + 12;
  CaseErrors e;
  e.hostIntrinsics = native;
  CameraIntrinsics& k = e.hostIntrinsics;
  // One focal error for both axes plus a small aspect part: a calibration's
  // fx and fy errors are strongly correlated.
  const double focal = n.intrinsicsFocalRel * gaussian(c.seed, draw, 0);
  const double aspect = 0.2 * n.intrinsicsFocalRel * gaussian(c.seed, draw, 1);
  k.fx *= 1.0 + focal + aspect;
  k.fy *= 1.0 + focal - aspect;
  k.cx += n.intrinsicsCentrePx * gaussian(c.seed, draw, 2);
  k.cy += n.intrinsicsCentrePx * gaussian(c.seed, draw, 3);
  k.dist[0] += n.intrinsicsDistortion * gaussian(c.seed, draw, 4);
  k.dist[1] += 0.5 * n.intrinsicsDistortion * gaussian(c.seed, draw, 5);
  e.clockOffsetErrorNs = static_cast<TimeNs>(std::llround(n.clockOffsetErrorMs * 1e6 * gaussian(c.seed, draw, 6)));
  e.qReferenceRegistration = expQuat(gaussian3(c.seed, draw + 1, 0) * deg2rad(n.referenceRegistrationDeg));
  // The reference's bodies at the t0 capture: the same noise as at each
  // measurement (the stream's index 0; measurements use their hold's index).
  e.qReferenceBodyAtT0 = expQuat(gaussian3(c.seed, kStreamScenarioMotion + 9, 0) * deg2rad(n.referenceNoiseDeg));
  e.hostNative = c.native;
  if (n.nativeAxisErrorDeg > 0) {
    const Vec3 n0 = axisFromRadiographic(c.side, c.native);
    const Quat err = expQuat(gaussian3(c.seed, draw + 1, 1) * deg2rad(n.nativeAxisErrorDeg));
    if (auto o = orientationFromAxis(c.side, err * n0)) e.hostNative = o->radiographic;
  }
  // The pelvis what-if IMU: a chip of the marker IMU's kind with its own
  // draws (stream draw + 2).
  PelvisImuErrors& p = e.pelvisImu;
  const uint64_t pelvisDraw = draw + 2;
  p.yawDriftDegPerMin = n.yawDriftDegPerMin * gaussian(c.seed, pelvisDraw, 0);
  p.gyroScaleError = n.gyroScaleError * gaussian(c.seed, pelvisDraw, 1);
  Vec3 dir = gaussian3(c.seed, pelvisDraw + 1, 0);
  if (dir.norm() < 1e-9) dir = Vec3::UnitX();
  p.accelOffsetC = dir.normalized() * (kGravityMps2 * std::tan(deg2rad(n.imuTiltBiasDeg)));
  p.latencyMs = n.imuLatencyMs;
  p.orientationNoiseDeg = n.imuOrientationNoiseDeg;
  return e;
}

Result<ModeSpec> parseModeSpec(const std::string& text) {
  ModeSpec m;
  m.label = text;
  const size_t colon = text.find(':');
  m.kind = text.substr(0, colon);
  if (m.kind != "mekf" && m.kind != "paper" && m.kind != "marker-only" && m.kind != "imu-only")
    return Error(ErrorCode::kInvalidArgument,
                 "\"" + text + "\": \"" + m.kind + "\" is not one of: mekf, paper, marker-only, imu-only");
  if (colon == std::string::npos) return m;
  std::string rest = text.substr(colon + 1);
  while (!rest.empty()) {
    const size_t comma = rest.find(',');
    const std::string opt = rest.substr(0, comma);
    rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
    auto number = [&](const std::string& key) -> std::optional<double> {
      if (opt.rfind(key + "=", 0) != 0) return std::nullopt;
      try {
        size_t used = 0;
        const double v = std::stod(opt.substr(key.size() + 1), &used);
        if (used == opt.size() - key.size() - 1 && v > 0 && std::isfinite(v)) return v;
      } catch (const std::exception&) {
      }
      return -1.0;
    };
    if (opt == "frame") {
      m.readAtFrame = true;
    } else if (opt == "pelvis-imu") {
      if (m.kind == "marker-only") return Error(ErrorCode::kInvalidArgument, "\"" + text + "\": marker-only has no IMU to compensate");
      m.pelvisImu = true;
    } else if (auto q = number("q")) {
      if (*q <= 0 || m.kind != "paper")
        return Error(ErrorCode::kInvalidArgument, "\"" + text + "\": q=X needs a positive number and the paper mode");
      m.paperProcessNoisePerS = *q;
    } else if (auto r = number("r")) {
      if (*r <= 0) return Error(ErrorCode::kInvalidArgument, "\"" + text + "\": r=X needs a positive number of degrees");
      m.markerSigmaDeg = *r;
    } else {
      return Error(ErrorCode::kInvalidArgument,
                   "\"" + text + "\": unknown option \"" + opt + "\" (options: frame, q=X, r=X, pelvis-imu)");
    }
  }
  return m;
}

}  // namespace paonav::validate
