#include "paonav/marker/gpio/status_led.h"

namespace paonav::marker::gpio {

const char* ledPatternName(LedPattern p) {
  switch (p) {
    case LedPattern::kOff: return "off";
    case LedPattern::kSolid: return "solid";
    case LedPattern::kSlowBlink: return "slow-blink";
    case LedPattern::kStarting: return "starting";
    case LedPattern::kFastBlink: return "fast-blink";
  }
  return "?";
}

bool ledLevel(LedPattern p, TimeNs t) {
  const TimeNs ms = (t / kNsPerMs) % 1000;
  switch (p) {
    case LedPattern::kOff: return false;
    case LedPattern::kSolid: return true;
    case LedPattern::kSlowBlink: return ms < 500;
    case LedPattern::kStarting: return ms < 80;
    case LedPattern::kFastBlink: return ms % 200 < 100;
  }
  return false;
}

std::optional<bool> acknowledgeLevel(TimeNs sinceStart) {
  if (sinceStart < 0 || sinceStart >= 300 * kNsPerMs) return std::nullopt;
  return (sinceStart / kNsPerMs) % 100 < 60;
}

Status StatusLed::update(TimeNs now) {
  bool on = ledLevel(pattern_, now);
  if (ackStart_ >= 0) {
    if (auto a = acknowledgeLevel(now - ackStart_)) on = *a;
    else ackStart_ = -1;
  }
  if (last_ == static_cast<int>(on)) return okStatus();
  PAONAV_TRY(output_->set(on));
  last_ = on;
  return okStatus();
}

}  // namespace paonav::marker::gpio
