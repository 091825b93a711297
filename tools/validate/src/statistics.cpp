#include "paonav/validate/statistics.h"

#include <algorithm>
#include <cmath>

namespace paonav::validate {

Result<double> percentile(std::span<const double> values, double p) {
  if (values.empty()) return Error(ErrorCode::kInvalidArgument, "percentile of an empty set");
  if (!(p >= 0.0 && p <= 100.0)) return Error(ErrorCode::kOutOfRange, "percentile outside [0, 100]");
  std::vector<double> v(values.begin(), values.end());
  std::sort(v.begin(), v.end());
  const double idx = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(idx));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

Result<ErrorStats> errorStats(std::span<const double> e) {
  if (e.empty()) return Error(ErrorCode::kInvalidArgument, "no errors to summarise");
  for (double x : e)
    if (!std::isfinite(x)) return Error(ErrorCode::kInvalidArgument, "an error value is not finite");
  ErrorStats s;
  s.n = e.size();
  double sumAbs = 0, sum2 = 0, sum = 0;
  for (double x : e) {
    sumAbs += std::abs(x);
    sum2 += x * x;
    sum += x;
    s.maxAbs = std::max(s.maxAbs, std::abs(x));
  }
  const auto n = static_cast<double>(e.size());
  s.meanAbs = sumAbs / n;
  s.rmse = std::sqrt(sum2 / n);
  s.bias = sum / n;
  s.median = percentile(e, 50).value();
  s.p5 = percentile(e, 5).value();
  s.p95 = percentile(e, 95).value();
  return s;
}

Result<double> pearson(std::span<const double> x, std::span<const double> y) {
  if (x.size() != y.size() || x.size() < 2)
    return Error(ErrorCode::kInvalidArgument, "correlation needs two series of equal length >= 2");
  const auto n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx <= 0 || syy <= 0) return Error(ErrorCode::kDegenerate, "correlation of a constant series");
  return sxy / std::sqrt(sxx * syy);
}

}  // namespace paonav::validate
