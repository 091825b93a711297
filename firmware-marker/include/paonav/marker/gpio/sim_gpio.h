#pragma once
// A simulated GPIO chip for tests and `--gpio sim`: outputs record every
// level change with its time and can notify a listener (the simulated
// BNO055's nRESET), inputs are driven by the test (or by nothing: a button
// never pressed) and report edges like the kernel does.

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "paonav/marker/gpio/gpio.h"

namespace paonav::marker::gpio {

struct LevelChange {
  TimeNs timeNs = 0;
  bool physicalHigh = false;  // electrical level (after activeLow)
};

class SimGpioChip final : public GpioChip {
 public:
  explicit SimGpioChip(const Clock& clock, unsigned lines = 32) : clock_(clock), lines_(lines) {}

  Result<std::unique_ptr<GpioOutput>> requestOutput(unsigned offset, const std::string& consumer,
                                                    bool initialActive, bool activeLow) override;
  Result<std::unique_ptr<GpioInput>> requestInput(unsigned offset, const std::string& consumer, bool activeLow,
                                                  Bias bias) override;
  std::string describe() const override { return "sim-gpio"; }

  // Test side. Electrical levels, as a probe on the pin would see them.
  void driveInput(unsigned offset, bool physicalHigh);
  std::vector<LevelChange> history(unsigned offset) const;
  bool physicalLevel(unsigned offset) const;
  // Called on every electrical change of an output line.
  void onOutputChange(unsigned offset, std::function<void(bool physicalHigh)> listener);
  bool requested(unsigned offset) const;

 private:
  struct Line {
    bool requested = false;
    bool output = false;
    bool activeLow = false;
    bool physicalHigh = false;
    std::vector<LevelChange> history;
    std::vector<GpioEdge> pendingEdges;
    std::function<void(bool)> listener;
  };
  friend class SimOutput;
  friend class SimInput;
  void setOutput(unsigned offset, bool active);
  void release(unsigned offset);
  Result<std::vector<GpioEdge>> takeEdges(unsigned offset);

  const Clock& clock_;
  unsigned lines_;
  mutable std::mutex mutex_;
  std::map<unsigned, Line> state_;
};

}  // namespace paonav::marker::gpio
