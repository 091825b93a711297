// Scenario files: TOML describing the generator parameters, models,
// occlusions and faults. Every key is optional; absent keys keep the
// built-in default. Errors name the file and key.
#include <cmath>

#include "paonav/common/scenario.h"

#include "paonav/common/aruco_dictionary.h"

namespace paonav {
namespace {

Quat quatFromRotvecDeg(const std::vector<double>& v) {
  return expQuat(Vec3(deg2rad(v[0]), deg2rad(v[1]), deg2rad(v[2])));
}

std::vector<double> rotvecDeg(const Quat& q) {
  const Vec3 r = logQuat(q) * kDegPerRad;
  return {r.x(), r.y(), r.z()};
}

// A time given as at_s / start_s, or as a phase name (+ offset_s).
bool readSpan(ConfigReader& r, const Scenario& sc, const char* startKey, TimeNs* start, TimeNs* end) {
  if (r.has("phase")) {
    const std::string name = r.string("phase", "");
    const Phase* p = sc.findPhase(name);
    if (!p) {
      r.fail("phase", "no phase named \"" + name + "\" (phases are idle, calibration-N, registration, attach, reorient-N, reorient-move-N, end)");
      return false;
    }
    *start = p->start + secToNs(r.number("offset_s", 0.0, {-1e6, 1e6}));
    *end = p->end;
    if (r.has("end_phase")) {
      const std::string en = r.string("end_phase", "");
      const Phase* e = sc.findPhase(en);
      if (!e) {
        r.fail("end_phase", "no phase named \"" + en + "\"");
        return false;
      }
      *end = e->end;
    }
    return true;
  }
  if (!r.has(startKey)) {
    r.fail(startKey, std::string("needs ") + startKey + " or phase");
    return false;
  }
  *start = secToNs(r.number(startKey, 0.0, {0.0, 1e6}));
  *end = *start;
  return true;
}

}  // namespace

Result<Scenario> Scenario::fromToml(const TomlDocument& doc) {
  // The built-in scenario's spec is the defaults; generating its motion
  // costs as much as the file's own, so it is done once.
  static const ScenarioSpec kDefaults = builtIn().spec();
  ScenarioSpec s = kDefaults;
  s.occlusions.clear();  // a file states its own occlusions
  ConfigReader r(doc);
  s.name = r.string("name", doc.source);
  s.seed = static_cast<uint64_t>(r.integer("seed", static_cast<int64_t>(s.seed), {0, 9e18}));

  s.marker.dictionary = r.string("marker.dictionary", s.marker.dictionary);
  if (auto d = arucoDictionaryId(s.marker.dictionary); !d) r.fail("marker.dictionary", d.error().message);
  s.marker.id = static_cast<int>(r.integer("marker.id", s.marker.id, {0, 1000}));
  s.marker.sizeM = r.number("marker.size_m", s.marker.sizeM, {0.005, 0.5});
  s.marker.printScale = r.number("marker.print_scale", s.marker.printScale, {0.8, 1.2});
  for (int i = 0; i < 4; ++i) {
    const std::string key = "marker.corner_error_mm_" + std::to_string(i);
    const Vec3 mm = s.marker.cornerErrorM[static_cast<size_t>(i)] * 1000.0;
    const auto v = r.numbers(key, {mm.x(), mm.y(), mm.z()}, 3);
    s.marker.cornerErrorM[static_cast<size_t>(i)] = Vec3(v[0], v[1], v[2]) / 1000.0;
  }

  ImuModel& imu = s.imu;
  imu.rateHz = r.number("imu.rate_hz", imu.rateHz, {1, 1000});
  imu.orientationNoiseDeg = r.number("imu.orientation_noise_deg", imu.orientationNoiseDeg, {0, 10});
  imu.tiltBiasDeg = r.number("imu.tilt_bias_deg", imu.tiltBiasDeg, {0, 10});
  imu.gyroScaleError = r.number("imu.gyro_scale_error", imu.gyroScaleError, {-0.2, 0.2});
  imu.slowRotationThresholdDps = r.number("imu.slow_rotation_threshold_dps", imu.slowRotationThresholdDps, {0, 100});
  imu.yawOffsetDeg = r.number("imu.yaw_offset_deg", imu.yawOffsetDeg, {-360, 360});
  imu.yawDriftDegPerMin = r.number("imu.yaw_drift_deg_per_min", imu.yawDriftDegPerMin, {-60, 60});
  imu.gyroNoiseDps = r.number("imu.gyro_noise_dps", imu.gyroNoiseDps, {0, 10});
  imu.gyroBiasDps = r.number("imu.gyro_bias_dps", imu.gyroBiasDps, {0, 10});
  imu.latencyMs = r.number("imu.latency_ms", imu.latencyMs, {0, 1000});
  imu.calibrationSettleS = r.number("imu.calibration_settle_s", imu.calibrationSettleS, {0, 600});
  imu.temperatureC = r.number("imu.temperature_c", imu.temperatureC, {-40, 85});
  imu.magNoiseUt = r.number("imu.mag_noise_ut", imu.magNoiseUt, {0, 50});
  imu.accelNoiseMps2 = r.number("imu.accel_noise_mps2", imu.accelNoiseMps2, {0, 5});

  CameraSimModel& cam = s.camera;
  CameraIntrinsics& k = cam.intrinsics;
  k.width = static_cast<int>(r.integer("camera.width", k.width, {16, 8192}));
  k.height = static_cast<int>(r.integer("camera.height", k.height, {16, 8192}));
  k.fx = r.number("camera.fx", k.fx, {1, 1e5});
  k.fy = r.number("camera.fy", k.fy, {1, 1e5});
  k.cx = r.number("camera.cx", k.width / 2.0, {0, 8192});
  k.cy = r.number("camera.cy", k.height / 2.0, {0, 8192});
  const auto dist = r.numbers("camera.dist", {k.dist.begin(), k.dist.end()}, 5);
  std::copy(dist.begin(), dist.end(), k.dist.begin());
  cam.fps = r.number("camera.fps", cam.fps, {1, 240});
  cam.pixelNoiseSigma = r.number("camera.pixel_noise", cam.pixelNoiseSigma, {0, 100});
  cam.blurSigmaPx = r.number("camera.blur_sigma_px", cam.blurSigmaPx, {0, 20});
  cam.exposureUs = r.number("camera.exposure_us", cam.exposureUs, {1, 1e6});
  cam.analogueGain = r.number("camera.analogue_gain", cam.analogueGain, {1, 64});
  cam.brightness = r.number("camera.brightness", cam.brightness, {0.05, 4});
  cam.lineTimeUs = r.number("camera.line_time_us", cam.lineTimeUs, {0, 1000});
  cam.motionBlur = r.boolean("camera.motion_blur", cam.motionBlur);
  cam.paperGray = r.number("camera.paper_gray", cam.paperGray, {0, 255});
  cam.inkGray = r.number("camera.ink_gray", cam.inkGray, {0, 255});

  const std::string side = r.string("plan.side", sideName(s.plan.side), {"left", "right"});
  s.plan.side = side == "left" ? Side::kLeft : Side::kRight;
  s.plan.nativeRadiographic.inclinationDeg =
      r.number("plan.native_inclination_deg", s.plan.nativeRadiographic.inclinationDeg, {0, 90});
  s.plan.nativeRadiographic.anteversionDeg =
      r.number("plan.native_anteversion_deg", s.plan.nativeRadiographic.anteversionDeg, {-45, 60});

  MotionSpec& m = s.motion;
  m.idleS = r.number("motion.idle_s", m.idleS, {0, 600});
  m.calibrationPoses = static_cast<int>(r.integer("motion.calibration_poses", m.calibrationPoses, {0, 200}));
  m.calibrationMoveS = r.number("motion.calibration_move_s", m.calibrationMoveS, {0.05, 60});
  m.calibrationHoldS = r.number("motion.calibration_hold_s", m.calibrationHoldS, {0.05, 60});
  m.calibrationTiltDeg = r.number("motion.calibration_tilt_deg", m.calibrationTiltDeg, {1, 60});
  m.calibrationDistanceM = r.number("motion.calibration_distance_m", m.calibrationDistanceM, {0.05, 3});
  m.transferS = r.number("motion.transfer_s", m.transferS, {0.05, 600});
  m.registrationS = r.number("motion.registration_s", m.registrationS, {0.1, 600});
  m.waitBeforeT0S = r.number("motion.wait_before_t0_s", m.waitBeforeT0S, {0, 7200});
  m.pelvisMotionDeg = r.number("motion.pelvis_motion_deg", m.pelvisMotionDeg, {0, 20});
  m.attachS = r.number("motion.attach_s", m.attachS, {0.1, 600});
  m.reorientations = static_cast<int>(r.integer("motion.reorientations", m.reorientations, {0, 1000}));
  m.reorientMoveS = r.number("motion.reorient_move_s", m.reorientMoveS, {0.05, 60});
  m.reorientHoldS = r.number("motion.reorient_hold_s", m.reorientHoldS, {0.05, 600});
  m.reorientMinDeg = r.number("motion.reorient_min_deg", m.reorientMinDeg, {0, 60});
  m.reorientMaxDeg = r.number("motion.reorient_max_deg", m.reorientMaxDeg, {0, 60});
  if (m.reorientMaxDeg < m.reorientMinDeg) r.fail("motion.reorient_max_deg", "is smaller than motion.reorient_min_deg");
  m.endS = r.number("motion.end_s", m.endS, {0, 600});
  m.markerDistanceM = r.number("motion.marker_distance_m", m.markerDistanceM, {0.05, 3});
  m.markerTiltDeg = r.number("motion.marker_tilt_deg", m.markerTiltDeg, {0, 70});
  m.pivotOffsetM = r.number("motion.pivot_offset_m", m.pivotOffsetM, {0, 0.5});

  s.qAI = quatFromRotvecDeg(r.numbers("mounting.imu_to_marker_rotvec_deg", rotvecDeg(s.qAI), 3));
  s.qWP = quatFromRotvecDeg(r.numbers("mounting.pelvis_in_world_rotvec_deg", rotvecDeg(s.qWP), 3));
  s.camInPelvis.q = quatFromRotvecDeg(r.numbers("mounting.camera_in_pelvis_rotvec_deg", rotvecDeg(s.camInPelvis.q), 3));
  s.qRegistrationError = quatFromRotvecDeg(
      r.numbers("mounting.registration_error_rotvec_deg", rotvecDeg(s.qRegistrationError), 3));
  const auto camT = r.numbers("mounting.camera_in_pelvis_m",
                              {s.camInPelvis.t.x(), s.camInPelvis.t.y(), s.camInPelvis.t.z()}, 3);
  s.camInPelvis.t = Vec3(camT[0], camT[1], camT[2]);

  // Occlusions and faults may refer to phases, so generate the motion first.
  auto generated = Scenario::fromSpec(s);
  if (!generated) return generated.error().wrap(doc.source);
  Scenario sc = std::move(generated).value();

  for (ConfigReader& o : r.tables("occlusion")) {
    Occlusion occ;
    if (!readSpan(o, sc, "start_s", &occ.start, &occ.end)) continue;
    if (o.has("end_s")) occ.end = secToNs(o.number("end_s", 0.0, {0, 1e6}));
    if (occ.end <= occ.start) o.fail("end_s", "occlusion ends before it starts");
    occ.fraction = o.number("fraction", 1.0, {0.0, 1.0});
    sc.spec_.occlusions.push_back(occ);
  }
  for (ConfigReader& f : r.tables("fault")) {
    FaultEvent ev;
    auto kind = parseFaultKind(f.string("kind", ""));
    if (!kind) {
      f.fail("kind", kind.error().message +
                         " (kinds: imu_nack_burst, imu_corrupt_bytes, imu_self_reset, imu_frozen_output, camera_blackout,"
                         " imu_drift, imu_timestamp_glitch, camera_timestamp_glitch)");
      continue;
    }
    ev.kind = *kind;
    TimeNs end = 0;
    if (!readSpan(f, sc, "at_s", &ev.at, &end)) continue;
    ev.duration = secToNs(f.number("duration_s", 0.0, {0, 600}));
    ev.count = static_cast<int>(f.integer("count", 1, {1, 1000000}));
    if (ev.kind == FaultKind::kImuDrift) {
      ev.rateDegS = f.number("rate_deg_s", 0.0, {0.0, 1000.0});
      const auto axis = f.numbers("axis_r", {0.0, 0.0, 1.0}, 3);
      const Vec3 a(axis[0], axis[1], axis[2]);
      if (a.norm() < 1e-9) f.fail("axis_r", "the drift axis must not be zero");
      else ev.axisR = a.normalized();
      if (ev.duration <= 0) f.fail("duration_s", "an imu_drift fault needs a duration");
    }
    if (ev.kind == FaultKind::kImuTimestampGlitch || ev.kind == FaultKind::kCameraTimestampGlitch) {
      ev.ahead = secToNs(f.number("ahead_s", 10.0, {-3600.0, 3600.0}));
      if (ev.duration <= 0) f.fail("duration_s", "a timestamp glitch needs a duration (shorter than a sample period: one sample)");
    }
    sc.spec_.faults.push_back(ev);
  }
  PAONAV_TRY(r.finish());
  std::sort(sc.spec_.faults.begin(), sc.spec_.faults.end(),
            [](const FaultEvent& a, const FaultEvent& b) { return a.at < b.at; });
  return sc;
}

Result<Scenario> Scenario::load(const std::string& spec) {
  if (spec.empty() || spec == "default") return builtIn();
  auto doc = loadToml(spec);
  if (!doc) return doc.error().wrap("scenario");
  return fromToml(*doc);
}

}  // namespace paonav
