#pragma once
// The push button that asks the host for APP registration: a contact that
// bounces for a few milliseconds. A press counts once the line has been
// stable "pressed" for the debounce time; it must be released (stable) before
// the next press counts. Edges carry kernel timestamps, so the decision does
// not depend on how often the loop looks.

#include <memory>
#include <optional>

#include "paonav/marker/gpio/gpio.h"

namespace paonav::marker::gpio {

// Pure logic, driven by edges and time (unit-testable without a line).
class Debouncer {
 public:
  explicit Debouncer(TimeNs stableTime, bool initialActive = false)
      : stable_(stableTime), level_(initialActive), debounced_(initialActive) {}
  // An edge seen at time t (logical level after the edge).
  void edge(bool active, TimeNs t);
  // Advances to `now`; returns true exactly once per debounced press.
  bool pressed(TimeNs now);
  bool debounced() const { return debounced_; }

 private:
  TimeNs stable_;
  bool level_;          // raw level after the last edge
  TimeNs lastEdge_ = 0; // time of that edge
  bool debounced_;
};

class Button {
 public:
  Button(std::unique_ptr<GpioInput> input, TimeNs debounceTime);
  // Polls edges (never blocks); true once per debounced press. Errors of the
  // line are returned, the debouncer keeps its state.
  Result<bool> poll(TimeNs now);
  uint64_t presses() const { return presses_; }

 private:
  std::unique_ptr<GpioInput> input_;
  Debouncer debouncer_;
  uint64_t presses_ = 0;
};

}  // namespace paonav::marker::gpio
