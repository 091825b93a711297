#pragma once
// The GPIO seam: a chip hands out single lines as outputs or edge-reporting
// inputs. Kept to what the marker needs (nRESET, status LED, push button) so
// a libgpiod 2.x backend is a small new file next to gpiod_gpio.cpp.
//
// Levels are logical: with activeLow set, true means "asserted" (line low).
// Line handles are RAII: destroying one releases the line.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"

namespace paonav::marker::gpio {

class GpioOutput {
 public:
  virtual ~GpioOutput() = default;
  virtual Status set(bool active) = 0;
  virtual bool get() const = 0;  // last value set
};

struct GpioEdge {
  bool active = false;  // logical level after the edge
  TimeNs timeNs = 0;    // CLOCK_MONOTONIC of the edge (kernel timestamp when available)
};

class GpioInput {
 public:
  virtual ~GpioInput() = default;
  virtual Result<bool> read() = 0;
  // Edges queued since the last call; never blocks.
  virtual Result<std::vector<GpioEdge>> pollEdges() = 0;
};

enum class Bias { kAsIs, kPullUp, kPullDown, kDisabled };

class GpioChip {
 public:
  virtual ~GpioChip() = default;
  virtual Result<std::unique_ptr<GpioOutput>> requestOutput(unsigned offset, const std::string& consumer,
                                                            bool initialActive, bool activeLow) = 0;
  virtual Result<std::unique_ptr<GpioInput>> requestInput(unsigned offset, const std::string& consumer,
                                                          bool activeLow, Bias bias) = 0;
  virtual std::string describe() const = 0;
};

}  // namespace paonav::marker::gpio
