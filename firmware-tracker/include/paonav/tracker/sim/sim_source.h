#pragma once
// The simulated camera: frames of the scenario's scene at the requested fps
// on the shared scenario timeline. Frame k is exposed around scenario time
// k / fps (the middle of its exposure, its capture time), i.e. CLOCK_MONOTONIC
// epoch + k / fps, and is handed over when a sensor would have it in memory:
// once the exposure of its last row has ended and that row was read out,
//   ready(k) = k / fps + exposure / 2 + line time * rows / 2
// (the scenario's camera model: a global shutter has no line time). That
// delay is the camera's, and the frame carries it (ready - capture).
//
// Rendering is the simulator's cost, not the camera's: a frame is rendered
// ahead, while a real sensor would still be exposing and reading it, and
// waits for its ready time. Its CPU is counted apart (counter
// sim_render_cpu_ms) so the tracker's own per-frame cost can be told from
// the simulator's; a render that ends after the ready time delays the frame
// and is counted (sim_render_late).
//
// If the consumer falls behind, the source skips to the newest frame in
// memory and counts the skipped ones: it never builds latency.

#include <memory>
#include <optional>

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
  std::vector<std::pair<std::string, uint64_t>> counters() const override;
  std::string describe() const override;

  TimeNs epoch() const { return epochNs_; }
  // Scenario time of frame k (the middle of its exposure), ns.
  TimeNs frameTime(uint64_t k) const;
  // Scenario time frame k is in memory and handed over, ns.
  TimeNs readyTime(uint64_t k) const { return frameTime(k) + readoutDelayNs_; }
  // ready - capture: the rest of the exposure and the readout, ns.
  TimeNs readoutDelay() const { return readoutDelayNs_; }

 private:
  SimSource(SceneRenderer renderer, const SourceConfig& config, TimeNs epochNs, const Clock& clock);
  // Renders frame nextIndex_ into pending_ unless it is there already.
  void renderPending();

  SceneRenderer renderer_;
  SourceConfig config_;
  TimeNs epochNs_;
  const Clock& clock_;
  TimeNs readoutDelayNs_ = 0;
  bool running_ = false;
  uint64_t nextIndex_ = 0;
  uint64_t dropped_ = 0;
  std::optional<Frame> pending_;  // frame nextIndex_, rendered ahead
  TimeNs renderCpuNs_ = 0;
  uint64_t rendered_ = 0;
  uint64_t renderLate_ = 0;
};

}  // namespace paonav::tracker::sim
