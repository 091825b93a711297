#pragma once
// What a study run writes: per-reorientation rows (CSV), the summary
// (summary.json: per fusion mode under modes.<name>), the Fig. 5 box plot and
// a short table for the terminal.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "paonav/common/result.h"
#include "paonav/validate/box_plot.h"
#include "paonav/validate/runner.h"

namespace paonav::validate {

struct ModeSummary {
  std::string mode;
  size_t measurements = 0;   // reorientations measured
  size_t valid = 0;          // with an estimate
  ErrorStats inclination, anteversion;
  double rInclination = 0.0, rAnteversion = 0.0;   // Pearson r, measured vs reference
  std::vector<std::string> caseNames;
  std::vector<ErrorStats> caseInclination, caseAnteversion;
};

// Summaries per mode, in the study's mode order. Errors: a mode without any
// valid measurement.
Result<std::vector<ModeSummary>> summarise(const Study& study, const std::vector<CaseResult>& cases);

nlohmann::json summaryJson(const Study& study, const std::vector<CaseResult>& cases,
                           const std::vector<ModeSummary>& modes);
Status writeMeasurementsCsv(const std::vector<CaseResult>& cases, const std::filesystem::path& path);
BoxPlotData boxPlotData(const Study& study, const std::vector<ModeSummary>& modes);
std::string summaryTable(const std::vector<ModeSummary>& modes);

}  // namespace paonav::validate
