#pragma once
// The status LED tells the person holding the marker what the firmware is
// doing, without a screen:
//   solid on        streaming, IMU fully calibrated
//   slow blink 1 Hz streaming, IMU still calibrating (move it gently)
//   short blip 1 Hz starting: reset / waiting for the chip / configuring
//   fast blink 5 Hz fault: recovering from an error, no valid data
//   three flashes   acknowledgement of a button press (overlays the rest)

#include <memory>
#include <optional>

#include "paonav/marker/gpio/gpio.h"

namespace paonav::marker::gpio {

enum class LedPattern { kOff, kSolid, kSlowBlink, kStarting, kFastBlink };
const char* ledPatternName(LedPattern p);

// Pure: the logical level of a pattern at time t (phase from t = 0).
bool ledLevel(LedPattern p, TimeNs t);
// The acknowledgement overlay: three 60 ms flashes in 300 ms; nullopt after.
std::optional<bool> acknowledgeLevel(TimeNs sinceStart);

class StatusLed {
 public:
  explicit StatusLed(std::unique_ptr<GpioOutput> output) : output_(std::move(output)) {}
  void setPattern(LedPattern p) { pattern_ = p; }
  LedPattern pattern() const { return pattern_; }
  void acknowledge(TimeNs now) { ackStart_ = now; }
  // Drives the line for time `now`; writes only on a change.
  Status update(TimeNs now);

 private:
  std::unique_ptr<GpioOutput> output_;
  LedPattern pattern_ = LedPattern::kStarting;
  TimeNs ackStart_ = -1;
  int last_ = -1;
};

}  // namespace paonav::marker::gpio
