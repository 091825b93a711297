#pragma once
// The simulated camera: frames of the scenario's scene at the requested fps
// on the shared scenario timeline. Frame k is exposed at scenario time
// k / fps, i.e. CLOCK_MONOTONIC epoch + k / fps, and is delivered once that
// time has come (as a sensor delivers after its exposure). If the consumer
// falls behind, the source skips to the current frame and counts the skipped
// ones: it never builds latency.

#include <memory>

#include "paonav/common/clock.h"
#include "paonav/common/scenario.h"
#include "paonav/tracker/frame_source.h"
#include "paonav/tracker/sim/scene_renderer.h"

namespace paonav::tracker::sim {

class SimSource final : public FrameSource {
 public:
  // epochNs: CLOCK_MONOTONIC of scenario time zero (resolved, not 0).
  static Result<std::unique_ptr<SimSource>> create(const Scenario& scenario, const SourceConfig& config,
                                                   TimeNs epochNs, const Clock& clock);

  Status start() override;
  void stop() override { running_ = false; }
  Result<std::optional<Frame>> next(int timeoutMs) override;
  uint64_t dropped() const override { return dropped_; }
  std::string describe() const override;

  TimeNs epoch() const { return epochNs_; }
  // Scenario time of frame k, ns.
  TimeNs frameTime(uint64_t k) const;

 private:
  SimSource(SceneRenderer renderer, const SourceConfig& config, TimeNs epochNs, const Clock& clock)
      : renderer_(std::move(renderer)), config_(config), epochNs_(epochNs), clock_(clock) {}

  SceneRenderer renderer_;
  SourceConfig config_;
  TimeNs epochNs_;
  const Clock& clock_;
  bool running_ = false;
  uint64_t nextIndex_ = 0;
  uint64_t dropped_ = 0;
};

}  // namespace paonav::tracker::sim
