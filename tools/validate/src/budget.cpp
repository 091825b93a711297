#include "paonav/validate/budget.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "paonav/common/atomic_file.h"

namespace paonav::validate {

const std::vector<BudgetSource>& budgetSources() {
  using N = NoiseModel;
  static const std::vector<BudgetSource> sources = {
      {"camera_noise", "sensor noise and optics blur",
       [](const N& f, N& n) { n.pixelNoiseSigma = f.pixelNoiseSigma; n.blurSigmaPx = f.blurSigmaPx; },
       [](const N& n) { return n.pixelNoiseSigma > 0 || n.blurSigmaPx > 0; }},
      {"jpeg", "frames through JPEG at the product's quality",
       [](const N& f, N& n) { n.jpegQuality = f.jpegQuality; }, [](const N& n) { return n.jpegQuality > 0; }},
      {"rolling_shutter", "rows exposed one after another",
       [](const N& f, N& n) { n.lineTimeUs = f.lineTimeUs; }, [](const N& n) { return n.lineTimeUs > 0; }},
      {"motion_blur", "motion integrated over the exposure",
       [](const N& f, N& n) { n.motionBlur = f.motionBlur; n.exposureUs = f.exposureUs; },
       [](const N& n) { return n.motionBlur; }},
      {"intrinsics", "host's camera model off by a calibration error",
       [](const N& f, N& n) {
         n.intrinsicsFocalRel = f.intrinsicsFocalRel;
         n.intrinsicsCentrePx = f.intrinsicsCentrePx;
         n.intrinsicsDistortion = f.intrinsicsDistortion;
       },
       [](const N& n) { return n.intrinsicsFocalRel > 0 || n.intrinsicsCentrePx > 0 || n.intrinsicsDistortion > 0; }},
      {"print_scale", "marker printed at the wrong size",
       [](const N& f, N& n) { n.printScaleRel = f.printScaleRel; }, [](const N& n) { return n.printScaleRel > 0; }},
      {"corners_flatness", "printed corner and flatness error",
       [](const N& f, N& n) { n.cornerErrorMm = f.cornerErrorMm; n.flatnessMm = f.flatnessMm; },
       [](const N& n) { return n.cornerErrorMm > 0 || n.flatnessMm > 0; }},
      {"imu_noise", "BNO055 fused-orientation white noise",
       [](const N& f, N& n) { n.imuOrientationNoiseDeg = f.imuOrientationNoiseDeg; },
       [](const N& n) { return n.imuOrientationNoiseDeg > 0; }},
      {"imu_tilt", "accelerometer offset in the body frame (orientation-dependent tilt)",
       [](const N& f, N& n) { n.imuTiltBiasDeg = f.imuTiltBiasDeg; }, [](const N& n) { return n.imuTiltBiasDeg > 0; }},
      {"gyro_scale", "gyro scale-factor error (heading)",
       [](const N& f, N& n) { n.gyroScaleError = f.gyroScaleError; }, [](const N& n) { return n.gyroScaleError > 0; }},
      {"heading_drift", "IMUPLUS heading drift (over the registration-to-t0 wait too)",
       [](const N& f, N& n) { n.yawDriftDegPerMin = f.yawDriftDegPerMin; },
       [](const N& n) { return n.yawDriftDegPerMin != 0; }},
      {"imu_latency", "fusion output latency",
       [](const N& f, N& n) { n.imuLatencyMs = f.imuLatencyMs; }, [](const N& n) { return n.imuLatencyMs > 0; }},
      {"imu_rate_threshold", "IMUPLUS not integrating rotation slower than its threshold",
       [](const N& f, N& n) { n.imuRateThresholdDps = f.imuRateThresholdDps; },
       [](const N& n) { return n.imuRateThresholdDps > 0; }},
      {"bno055_registers", "samples through the simulated chip's registers and the driver",
       [](const N& f, N& n) { n.bno055Registers = f.bno055Registers; }, [](const N& n) { return n.bno055Registers; }},
      {"clock_offset", "host's clock-offset error between marker and tracker",
       [](const N& f, N& n) { n.clockOffsetErrorMs = f.clockOffsetErrorMs; },
       [](const N& n) { return n.clockOffsetErrorMs > 0; }},
      {"pelvis_motion", "pelvis turning in reorientation moves",
       [](const N& f, N& n) { n.pelvisMotionDeg = f.pelvisMotionDeg; }, [](const N& n) { return n.pelvisMotionDeg > 0; }},
      {"registration_device", "registration device vs the true APP",
       [](const N& f, N& n) { n.registrationToleranceDeg = f.registrationToleranceDeg; },
       [](const N& n) { return n.registrationToleranceDeg > 0; }},
      {"native_axis", "host's native angles from its own plan, not the reference's",
       [](const N& f, N& n) { n.nativeAxisErrorDeg = f.nativeAxisErrorDeg; },
       [](const N& n) { return n.nativeAxisErrorDeg > 0; }},
      {"reference", "reference tracker's own registration and body noise (at t0 and at each measurement)",
       [](const N& f, N& n) {
         n.referenceRegistrationDeg = f.referenceRegistrationDeg;
         n.referenceNoiseDeg = f.referenceNoiseDeg;
       },
       [](const N& n) { return n.referenceRegistrationDeg > 0 || n.referenceNoiseDeg > 0; }},
  };
  return sources;
}

NoiseModel withoutSources(const NoiseModel& full) {
  NoiseModel n;
  n.pixelNoiseSigma = 0;
  n.blurSigmaPx = 0;
  n.jpegQuality = 0;
  n.lineTimeUs = 0;
  n.motionBlur = false;
  n.exposureUs = full.exposureUs;
  n.intrinsicsFocalRel = n.intrinsicsCentrePx = n.intrinsicsDistortion = 0;
  n.printScaleRel = n.cornerErrorMm = n.flatnessMm = 0;
  n.imuOrientationNoiseDeg = n.imuTiltBiasDeg = n.gyroScaleError = n.yawDriftDegPerMin = n.imuLatencyMs = 0;
  n.imuRateThresholdDps = 0;
  n.bno055Registers = false;
  n.clockOffsetErrorMs = 0;
  n.pelvisMotionDeg = 0;
  n.registrationToleranceDeg = 0;
  n.referenceRegistrationDeg = n.referenceNoiseDeg = 0;
  n.nativeAxisErrorDeg = 0;
  // The workflow, not an error: kept in every variant.
  n.waitBeforeT0S = full.waitBeforeT0S;
  n.occlusionFraction = full.occlusionFraction;
  n.occlusionRun = full.occlusionRun;
  return n;
}

std::vector<Variant> budgetVariants(const Study& full) {
  std::vector<Variant> out;
  Study none = full;
  none.noise = withoutSources(full.noise);
  out.push_back({"none", "every error source off", none, 0.0});
  for (const BudgetSource& s : budgetSources()) {
    if (!s.active(full.noise)) continue;
    Study one = none;
    s.enable(full.noise, one.noise);
    out.push_back({s.name, s.what, one, 0.0});
  }
  out.push_back({"all", "every source at the study's magnitude", full, 0.0});
  return out;
}

std::vector<Variant> whatIfVariants(const Study& full) {
  std::vector<Variant> out;
  out.push_back({"as-studied", "the study as it is", full, 0.0});
  Study pelvis = full;
  for (const std::string& m : full.modes) {
    auto spec = parseModeSpec(m);
    if (!spec || spec->kind == "marker-only" || spec->pelvisImu) continue;
    pelvis.modes.push_back(m + (m.find(':') == std::string::npos ? ":" : ",") + "pelvis-imu");
  }
  out.push_back({"pelvis-imu", "an IMU on the tracking unit compensates pelvis motion", pelvis, 0.0});
  Study larger = full;
  for (StudyCase& c : larger.cases) c.markerSizeM = 0.05;
  out.push_back({"larger-marker", "a 50 mm marker instead of the case's", larger, 0.0});
  out.push_back({"120-fps", "the camera at 120 frames/s", full, 120.0});
  return out;
}

Status writeVariantsCsv(const std::vector<VariantResult>& rows, const std::filesystem::path& path) {
  std::ostringstream os;
  os << "variant,mode,measured,valid,mad_inclination_deg,mad_anteversion_deg,rmse_inclination_deg,"
        "rmse_anteversion_deg,max_inclination_deg,max_anteversion_deg\n";
  char buf[512];
  for (const VariantResult& r : rows)
    for (const ModeSummary& m : r.modes) {
      std::snprintf(buf, sizeof buf, "%s,\"%s\",%zu,%zu,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", r.variant.name.c_str(),
                    m.mode.c_str(), m.measurements, m.valid, m.inclination.meanAbs, m.anteversion.meanAbs,
                    m.inclination.rmse, m.anteversion.rmse, m.inclination.maxAbs, m.anteversion.maxAbs);
      os << buf;
    }
  return writeFileAtomic(path, os.str());
}

nlohmann::json variantsJson(const std::vector<VariantResult>& rows) {
  nlohmann::json j = nlohmann::json::array();
  for (const VariantResult& r : rows) {
    nlohmann::json v;
    v["variant"] = r.variant.name;
    v["what"] = r.variant.what;
    if (r.variant.fps > 0) v["fps"] = r.variant.fps;
    for (const ModeSummary& m : r.modes)
      v["modes"][m.mode] = {{"measured", m.measurements},
                            {"valid", m.valid},
                            {"mad_inclination_deg", m.inclination.meanAbs},
                            {"mad_anteversion_deg", m.anteversion.meanAbs},
                            {"rmse_inclination_deg", m.inclination.rmse},
                            {"rmse_anteversion_deg", m.anteversion.rmse}};
    j.push_back(v);
  }
  return j;
}

std::string variantsTable(const std::vector<VariantResult>& rows) {
  std::ostringstream os;
  if (rows.empty()) return "";
  size_t width = 8;
  for (const VariantResult& r : rows) width = std::max(width, r.variant.name.size());
  std::vector<std::string> modes;
  for (const VariantResult& r : rows)
    for (const ModeSummary& m : r.modes)
      if (std::find(modes.begin(), modes.end(), m.mode) == modes.end()) modes.push_back(m.mode);
  os << "MAD inclination / anteversion, degrees, per mode (" << modes.size() << " modes):\n";
  for (size_t i = 0; i < modes.size(); ++i) os << "  [" << i + 1 << "] " << modes[i] << "\n";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%-*s", static_cast<int>(width), "variant");
  os << buf;
  for (size_t i = 0; i < modes.size(); ++i) {
    std::snprintf(buf, sizeof buf, " | %13s", ("[" + std::to_string(i + 1) + "]").c_str());
    os << buf;
  }
  os << "\n";
  for (const VariantResult& r : rows) {
    std::snprintf(buf, sizeof buf, "%-*s", static_cast<int>(width), r.variant.name.c_str());
    os << buf;
    for (const std::string& mode : modes) {
      auto it = std::find_if(r.modes.begin(), r.modes.end(), [&](const ModeSummary& m) { return m.mode == mode; });
      if (it == r.modes.end())
        std::snprintf(buf, sizeof buf, " | %13s", "-");
      else
        std::snprintf(buf, sizeof buf, " | %6.3f %6.3f", it->inclination.meanAbs, it->anteversion.meanAbs);
      os << buf;
    }
    os << "\n";
  }
  return os.str();
}

BoxPlotData variantsPlot(const std::string& title, const std::vector<VariantResult>& rows) {
  BoxPlotData d;
  d.title = title;
  for (const VariantResult& r : rows) d.cases.push_back(r.variant.name);
  if (rows.empty()) return d;
  // The modes every variant has, in the first variant's order.
  for (const ModeSummary& m0 : rows.front().modes) {
    BoxSeries inc{m0.mode, {}}, ant{m0.mode, {}};
    bool everywhere = true;
    for (const VariantResult& r : rows) {
      auto it = std::find_if(r.modes.begin(), r.modes.end(), [&](const ModeSummary& m) { return m.mode == m0.mode; });
      if (it == r.modes.end()) {
        everywhere = false;
        break;
      }
      inc.perCase.push_back(it->inclination);
      ant.perCase.push_back(it->anteversion);
    }
    if (!everywhere) continue;
    d.inclination.push_back(std::move(inc));
    d.anteversion.push_back(std::move(ant));
  }
  return d;
}

}  // namespace paonav::validate
