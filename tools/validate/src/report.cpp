#include "paonav/validate/report.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "paonav/common/atomic_file.h"

namespace paonav::validate {
namespace {

nlohmann::json statsJson(const ErrorStats& s) {
  return {{"n", s.n},           {"mad_deg", s.meanAbs}, {"rmse_deg", s.rmse}, {"max_deg", s.maxAbs},
          {"bias_deg", s.bias}, {"median_deg", s.median}, {"p5_deg", s.p5},   {"p95_deg", s.p95}};
}

}  // namespace

Result<std::vector<ModeSummary>> summarise(const Study& study, const std::vector<CaseResult>& cases) {
  std::vector<ModeSummary> out;
  for (const std::string& mode : study.modes) {
    ModeSummary s;
    s.mode = mode;
    std::vector<double> ei, ea, mi, ri, ma, ra;
    for (const CaseResult& c : cases) {
      std::vector<double> ci, ca;
      for (const Measurement& m : c.measurements) {
        if (m.mode != mode) continue;
        ++s.measurements;
        if (!m.valid) continue;
        ++s.valid;
        ci.push_back(m.errorInclinationDeg());
        ca.push_back(m.errorAnteversionDeg());
        mi.push_back(m.measured.inclinationDeg);
        ri.push_back(m.reference.inclinationDeg);
        ma.push_back(m.measured.anteversionDeg);
        ra.push_back(m.reference.anteversionDeg);
      }
      ei.insert(ei.end(), ci.begin(), ci.end());
      ea.insert(ea.end(), ca.begin(), ca.end());
      s.caseNames.push_back(c.caseName);
      s.caseInclination.push_back(ci.empty() ? ErrorStats{} : errorStats(ci).value());
      s.caseAnteversion.push_back(ca.empty() ? ErrorStats{} : errorStats(ca).value());
    }
    if (ei.empty()) return Error(ErrorCode::kDegenerate, "mode " + mode + " produced no valid measurement");
    s.inclination = errorStats(ei).value();
    s.anteversion = errorStats(ea).value();
    s.rInclination = pearson(mi, ri).valueOr(0.0);
    s.rAnteversion = pearson(ma, ra).valueOr(0.0);
    out.push_back(std::move(s));
  }
  return out;
}

nlohmann::json summaryJson(const Study& study, const std::vector<CaseResult>& cases,
                           const std::vector<ModeSummary>& modes) {
  nlohmann::json j;
  j["study"] = study.name;
  j["description"] = study.description;
  j["reorientations_per_case"] = study.reorientations;
  nlohmann::json cs = nlohmann::json::array();
  for (const CaseResult& c : cases)
    cs.push_back({{"name", c.caseName},
                  {"calibration_error_deg", c.calibrationErrorDeg},
                  {"calibration_residual_deg", c.calibrationResidualDeg},
                  {"calibration_pairs", c.calibrationPairs},
                  {"registration_error_deg", c.registrationErrorDeg},
                  {"frames_per_second", c.framesPerSecond}});
  j["cases"] = cs;
  for (const ModeSummary& m : modes) {
    nlohmann::json mj;
    mj["measurements"] = m.measurements;
    mj["valid"] = m.valid;
    mj["mad_inclination_deg"] = m.inclination.meanAbs;
    mj["mad_anteversion_deg"] = m.anteversion.meanAbs;
    mj["rmse_inclination_deg"] = m.inclination.rmse;
    mj["rmse_anteversion_deg"] = m.anteversion.rmse;
    mj["max_inclination_deg"] = m.inclination.maxAbs;
    mj["max_anteversion_deg"] = m.anteversion.maxAbs;
    mj["bias_inclination_deg"] = m.inclination.bias;
    mj["bias_anteversion_deg"] = m.anteversion.bias;
    mj["r_inclination"] = m.rInclination;
    mj["r_anteversion"] = m.rAnteversion;
    nlohmann::json pc = nlohmann::json::array();
    for (size_t i = 0; i < m.caseNames.size(); ++i)
      pc.push_back({{"case", m.caseNames[i]},
                    {"inclination", statsJson(m.caseInclination[i])},
                    {"anteversion", statsJson(m.caseAnteversion[i])}});
    mj["cases"] = pc;
    j["modes"][m.mode] = mj;
  }
  return j;
}

Status writeMeasurementsCsv(const std::vector<CaseResult>& cases, const std::filesystem::path& path) {
  std::ostringstream os;
  os << "case,reorientation,mode,valid,optical,truth_inclination_deg,truth_anteversion_deg,"
        "reference_inclination_deg,reference_anteversion_deg,measured_inclination_deg,"
        "measured_anteversion_deg,error_inclination_deg,error_anteversion_deg,filter_error_deg,filter_sigma_deg\n";
  char buf[512];
  for (const CaseResult& c : cases)
    for (const Measurement& m : c.measurements) {
      std::snprintf(buf, sizeof buf, "%s,%d,%s,%d,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", m.caseName.c_str(),
                    m.reorientation, m.mode.c_str(), m.valid ? 1 : 0, m.optical ? 1 : 0, m.truth.inclinationDeg,
                    m.truth.anteversionDeg, m.reference.inclinationDeg, m.reference.anteversionDeg,
                    m.measured.inclinationDeg, m.measured.anteversionDeg,
                    m.valid ? m.errorInclinationDeg() : 0.0, m.valid ? m.errorAnteversionDeg() : 0.0, m.valid ? m.filterErrorDeg : 0.0,
                    m.valid ? m.filterSigmaDeg : 0.0);
      os << buf;
    }
  return writeFileAtomic(path, os.str());
}

BoxPlotData boxPlotData(const Study& study, const std::vector<ModeSummary>& modes) {
  BoxPlotData d;
  d.title = "paonav validation (" + study.name + "): error vs reference per case";
  if (!modes.empty()) d.cases = modes.front().caseNames;
  for (const ModeSummary& m : modes) {
    d.inclination.push_back({m.mode, m.caseInclination});
    d.anteversion.push_back({m.mode, m.caseAnteversion});
  }
  return d;
}

std::string summaryTable(const std::vector<ModeSummary>& modes) {
  std::ostringstream os;
  char buf[256];
  int width = 12;  // mode labels carry their options ("paper:frame,q=1e-4,r=0.5")
  for (const ModeSummary& m : modes) width = std::max(width, static_cast<int>(m.mode.size()));
  std::snprintf(buf, sizeof buf, "%-*s %5s | %8s %8s %8s %7s | %8s %8s %8s %7s\n", width, "mode", "N", "MAD inc", "RMSE",
                "max", "r", "MAD ant", "RMSE", "max", "r");
  os << buf;
  for (const ModeSummary& m : modes) {
    std::snprintf(buf, sizeof buf, "%-*s %5zu | %8.3f %8.3f %8.3f %7.4f | %8.3f %8.3f %8.3f %7.4f\n", width, m.mode.c_str(),
                  m.valid, m.inclination.meanAbs, m.inclination.rmse, m.inclination.maxAbs, m.rInclination,
                  m.anteversion.meanAbs, m.anteversion.rmse, m.anteversion.maxAbs, m.rAnteversion);
    os << buf;
    if (m.valid != m.measurements)
      os << "             (" << (m.measurements - m.valid) << " of " << m.measurements << " had no estimate)\n";
  }
  os << "(degrees; errors = paonav - reference tracker; the paper: MAD 1.63 inc / 1.55 ant, r 0.99 / 0.96)\n";
  return os.str();
}

}  // namespace paonav::validate
