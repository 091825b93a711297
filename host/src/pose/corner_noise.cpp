#include "paonav/host/pose/corner_noise.h"

#include <algorithm>
#include <cmath>

namespace paonav::host {

void CornerNoiseEstimate::add(double rmsPx) {
  if (!std::isfinite(rmsPx) || rmsPx < 0.0) return;
  const double v = 2.0 * rmsPx * rmsPx;
  recent_.push_back(v);
  sum_ += v;
  while (recent_.size() > std::max<std::size_t>(options_.window, 1)) {
    sum_ -= recent_.front();
    recent_.pop_front();
  }
  // The running sum drifts by rounding over a long run: recompute now and then.
  if (recent_.size() == options_.window && (++adds_ % 1024) == 0) {
    sum_ = 0.0;
    for (double x : recent_) sum_ += x;
  }
}

double CornerNoiseEstimate::sigmaPx() const {
  // The prior stands in for the poses not yet seen: after priorPoses of
  // them the figure is the corners' alone.
  const double n = static_cast<double>(recent_.size());
  const double n0 = std::max(options_.priorPoses - n, 0.0);
  if (n0 + n <= 0.0) return std::max(options_.priorSigmaPx, options_.minSigmaPx);
  const double random = (n0 * options_.priorSigmaPx * options_.priorSigmaPx + std::max(sum_, 0.0)) / (n0 + n);
  const double sys = options_.systematicPx;
  // Until the residuals speak, the configured figure is the whole noise.
  const double var = n0 > 0.0 ? (n0 * options_.priorSigmaPx * options_.priorSigmaPx + std::max(sum_, 0.0) +
                                 n * sys * sys) / (n0 + n)
                              : random + sys * sys;
  return std::max(std::sqrt(var), options_.minSigmaPx);
}

}  // namespace paonav::host
