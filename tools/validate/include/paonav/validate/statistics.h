#pragma once
// Agreement statistics of the validation study, as the paper reports them
// (mean absolute difference, correlation, per-case median and 5th/95th
// percentiles) plus RMSE, maximum and bias.

#include <span>
#include <vector>

#include "paonav/common/result.h"

namespace paonav::validate {

// Percentile p in [0, 100] with linear interpolation between order
// statistics (index p/100 * (n - 1)), the definition numpy uses by default.
Result<double> percentile(std::span<const double> values, double p);

struct ErrorStats {
  size_t n = 0;
  double meanAbs = 0.0;   // mean absolute difference (the paper's "MAD")
  double rmse = 0.0;
  double maxAbs = 0.0;
  double bias = 0.0;      // mean signed error
  double median = 0.0;
  double p5 = 0.0;
  double p95 = 0.0;
};

// Statistics of signed errors (measured - reference).
Result<ErrorStats> errorStats(std::span<const double> errors);

// Pearson correlation of two equally long series; kDegenerate when either is constant.
Result<double> pearson(std::span<const double> x, std::span<const double> y);

}  // namespace paonav::validate
