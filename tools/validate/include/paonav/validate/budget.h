#pragma once
// The error budget (paonav-validate --budget): the study run with every error
// source off ("none"), with each source alone at the study's magnitude, and
// with all of them ("all"), so each mode's MAD can be read per source. And
// the what-if variants (--what-if): design changes run on the study as it is.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "paonav/common/result.h"
#include "paonav/validate/box_plot.h"
#include "paonav/validate/report.h"
#include "paonav/validate/study.h"

namespace paonav::validate {

struct BudgetSource {
  std::string name;         // "imu_tilt"
  std::string what;         // one line for the table
  // Copies this source's magnitudes from `full` into `n`.
  std::function<void(const NoiseModel& full, NoiseModel& n)> enable;
  // True when the source is on in `n` (a source at zero is not run alone).
  std::function<bool(const NoiseModel& n)> active;
};
const std::vector<BudgetSource>& budgetSources();

// Every source off; the workflow (occlusions, registration-to-t0 wait) kept.
NoiseModel withoutSources(const NoiseModel& full);

struct Variant {
  std::string name;         // "none", a source name, "all", or a what-if
  std::string what;
  Study study;
  double fps = 0.0;         // > 0: this frame rate instead of the command line's
};
// none, each active source alone, all.
std::vector<Variant> budgetVariants(const Study& full);
// as-studied, pelvis-imu (each IMU mode also with an IMU on the tracking
// unit), larger-marker (50 mm instead of the case's), 120-fps.
std::vector<Variant> whatIfVariants(const Study& full);

struct VariantResult {
  Variant variant;
  std::vector<ModeSummary> modes;
};

// One row per variant and mode.
Status writeVariantsCsv(const std::vector<VariantResult>& rows, const std::filesystem::path& path);
nlohmann::json variantsJson(const std::vector<VariantResult>& rows);
// MAD inclination / anteversion, a column pair per mode (modes of the first row).
std::string variantsTable(const std::vector<VariantResult>& rows);
// x axis: the variants; one box per mode of each variant's pooled errors.
BoxPlotData variantsPlot(const std::string& title, const std::vector<VariantResult>& rows);

}  // namespace paonav::validate
