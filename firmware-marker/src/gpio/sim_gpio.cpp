#include "paonav/marker/gpio/sim_gpio.h"

namespace paonav::marker::gpio {

class SimOutput final : public GpioOutput {
 public:
  SimOutput(SimGpioChip& chip, unsigned offset, bool value) : chip_(chip), offset_(offset), value_(value) {}
  ~SimOutput() override { chip_.release(offset_); }
  SimOutput(const SimOutput&) = delete;
  SimOutput& operator=(const SimOutput&) = delete;
  Status set(bool active) override {
    chip_.setOutput(offset_, active);
    value_ = active;
    return okStatus();
  }
  bool get() const override { return value_; }

 private:
  SimGpioChip& chip_;
  unsigned offset_;
  bool value_;
};

class SimInput final : public GpioInput {
 public:
  SimInput(SimGpioChip& chip, unsigned offset) : chip_(chip), offset_(offset) {}
  ~SimInput() override { chip_.release(offset_); }
  SimInput(const SimInput&) = delete;
  SimInput& operator=(const SimInput&) = delete;
  Result<bool> read() override {
    std::lock_guard lock(chip_.mutex_);
    const auto& l = chip_.state_[offset_];
    return l.physicalHigh != l.activeLow;
  }
  Result<std::vector<GpioEdge>> pollEdges() override { return chip_.takeEdges(offset_); }

 private:
  SimGpioChip& chip_;
  unsigned offset_;
};

Result<std::unique_ptr<GpioOutput>> SimGpioChip::requestOutput(unsigned offset, const std::string& consumer,
                                                               bool initialActive, bool activeLow) {
  std::function<void(bool)> listener;
  bool level = false;
  {
    std::lock_guard lock(mutex_);
    if (offset >= lines_) return Error(ErrorCode::kInvalidArgument, "sim-gpio has no line " + std::to_string(offset));
    Line& l = state_[offset];
    if (l.requested) return Error(ErrorCode::kUnavailable, "sim-gpio line " + std::to_string(offset) + " is busy (" + consumer + ")");
    l.requested = true;
    l.output = true;
    l.activeLow = activeLow;
    level = initialActive != activeLow;
    if (l.history.empty() || l.physicalHigh != level) l.history.push_back({clock_.now(), level});
    l.physicalHigh = level;
    listener = l.listener;
  }
  if (listener) listener(level);
  return std::unique_ptr<GpioOutput>(new SimOutput(*this, offset, initialActive));
}

Result<std::unique_ptr<GpioInput>> SimGpioChip::requestInput(unsigned offset, const std::string& consumer,
                                                             bool activeLow, Bias bias) {
  std::lock_guard lock(mutex_);
  if (offset >= lines_) return Error(ErrorCode::kInvalidArgument, "sim-gpio has no line " + std::to_string(offset));
  Line& l = state_[offset];
  if (l.requested) return Error(ErrorCode::kUnavailable, "sim-gpio line " + std::to_string(offset) + " is busy (" + consumer + ")");
  l.requested = true;
  l.output = false;
  l.activeLow = activeLow;
  // An undriven input sits at its bias (a button with pull-up reads high).
  if (l.history.empty()) l.physicalHigh = bias == Bias::kPullUp;
  return std::unique_ptr<GpioInput>(new SimInput(*this, offset));
}

void SimGpioChip::setOutput(unsigned offset, bool active) {
  std::function<void(bool)> listener;
  bool level = false;
  {
    std::lock_guard lock(mutex_);
    Line& l = state_[offset];
    level = active != l.activeLow;
    if (level == l.physicalHigh) return;
    l.physicalHigh = level;
    l.history.push_back({clock_.now(), level});
    listener = l.listener;
  }
  if (listener) listener(level);  // outside the lock: the listener may call back
}

void SimGpioChip::release(unsigned offset) {
  std::lock_guard lock(mutex_);
  Line& l = state_[offset];
  l.requested = false;
  l.pendingEdges.clear();
}

Result<std::vector<GpioEdge>> SimGpioChip::takeEdges(unsigned offset) {
  std::lock_guard lock(mutex_);
  std::vector<GpioEdge> out;
  out.swap(state_[offset].pendingEdges);
  return out;
}

void SimGpioChip::driveInput(unsigned offset, bool physicalHigh) {
  std::lock_guard lock(mutex_);
  Line& l = state_[offset];
  if (l.physicalHigh == physicalHigh && !l.history.empty()) return;
  const bool changed = l.physicalHigh != physicalHigh;
  l.physicalHigh = physicalHigh;
  const TimeNs now = clock_.now();
  l.history.push_back({now, physicalHigh});
  if (changed && l.requested && !l.output) l.pendingEdges.push_back({physicalHigh != l.activeLow, now});
}

std::vector<LevelChange> SimGpioChip::history(unsigned offset) const {
  std::lock_guard lock(mutex_);
  auto it = state_.find(offset);
  return it == state_.end() ? std::vector<LevelChange>{} : it->second.history;
}

bool SimGpioChip::physicalLevel(unsigned offset) const {
  std::lock_guard lock(mutex_);
  auto it = state_.find(offset);
  return it != state_.end() && it->second.physicalHigh;
}

void SimGpioChip::onOutputChange(unsigned offset, std::function<void(bool)> listener) {
  std::lock_guard lock(mutex_);
  state_[offset].listener = std::move(listener);
}

bool SimGpioChip::requested(unsigned offset) const {
  std::lock_guard lock(mutex_);
  auto it = state_.find(offset);
  return it != state_.end() && it->second.requested;
}

}  // namespace paonav::marker::gpio
