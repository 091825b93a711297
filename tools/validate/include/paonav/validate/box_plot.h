#pragma once
// The paper's Fig. 5: per case, the 5th-95th percentile range of the signed
// error as a box with the median as a red line; anteversion on top,
// inclination below; one box per fusion mode, side by side. Drawn with cairo
// into PNG and SVG from the same code.

#include <filesystem>
#include <string>
#include <vector>

#include "paonav/common/result.h"
#include "paonav/validate/statistics.h"

namespace paonav::validate {

struct BoxSeries {
  std::string mode;                  // legend label
  std::vector<ErrorStats> perCase;   // one per case, same order as BoxPlotData::cases
};

struct BoxPlotData {
  std::string title;
  std::vector<std::string> cases;    // x-axis labels, e.g. "P1 L"
  std::vector<BoxSeries> anteversion;
  std::vector<BoxSeries> inclination;
};

// Writes either file when its path is not empty.
Status writeBoxPlot(const BoxPlotData& data, const std::filesystem::path& png, const std::filesystem::path& svg);

}  // namespace paonav::validate
