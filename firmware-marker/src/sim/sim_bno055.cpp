// The simulated BNO055's bus side: transfers, the register rules of the
// datasheet (which register is writable when), resets, POST, self test, mode
// switches and faults. The outputs and the calibration model are in
// sim_bno055_model.cpp.
#include "paonav/marker/sim/sim_bno055.h"

#include <algorithm>
#include <cmath>

#include "paonav/common/noise.h"

namespace paonav::marker::sim {
using namespace bno055;

namespace {

constexpr uint64_t kStreamSimCorruption = 40;
constexpr uint64_t kStreamSimOffsets = 41;
// Highest register address of each page's map (datasheet table 4-2, 4-3).
constexpr uint8_t kPage0Last = 0x6A;
constexpr uint8_t kPage1Last = 0x5F;
// Page 1: INT_MSK and INT_EN, writable in any operation mode.
constexpr uint8_t kIntMsk = 0x0F;
constexpr uint8_t kIntEn = 0x10;
constexpr uint8_t kUniqueId = 0x50;
// How long the chip holds SCL: while its MCU is busy (POST, self test, mode
// switch), and while it latches a new sample into the output registers.
constexpr TimeNs kBusyStretch = 500'000;
constexpr TimeNs kLatchStretch = 100'000;
constexpr TimeNs kLatchWindow = 1 * kNsPerMs;

int16_t clampS16(double v) { return static_cast<int16_t>(std::clamp(std::lround(v), -32768L, 32767L)); }

bool isPage0ConfigRegister(uint8_t reg) {
  return reg == addr(Reg::kUnitSel) || reg == addr(Reg::kPwrMode) || reg == addr(Reg::kTempSource) ||
         reg == addr(Reg::kAxisMapConfig) || reg == addr(Reg::kAxisMapSign) ||
         (reg >= 0x43 && reg <= 0x54) ||  // SIC matrix
         (reg >= addr(Reg::kAccOffset) && reg < addr(Reg::kAccOffset) + kProfileBytes);
}

}  // namespace

SimBno055::SimBno055(Scenario scenario, const Clock& clock, SimBno055Options options)
    : scenario_(std::move(scenario)), clock_(clock), options_(options) {
  // The chip's own offsets: fixed per scenario seed, plausible magnitudes.
  const uint64_t seed = scenario_.spec().seed;
  auto draw = [&](uint64_t i, double scale) { return clampS16(gaussian(seed, kStreamSimOffsets, i) * scale); };
  for (size_t i = 0; i < 3; ++i) {
    trueProfile_.accOffset[i] = draw(i, 15.0);
    trueProfile_.magOffset[i] = draw(3 + i, 80.0);
    trueProfile_.gyrOffset[i] = draw(6 + i, 3.0);
  }
  trueProfile_.accRadius = 1000;
  trueProfile_.magRadius = static_cast<int16_t>(600 + std::abs(draw(9, 40.0)));
  const TimeNs now = clock_.now();
  lastFaultCheck_ = now - options_.epoch;
  resetRegisters();
  page0_[addr(Reg::kStResult)] = options_.selfTestResult & 0x0F;
  if (!options_.alreadyPowered) startPowerOn(now);
}

void SimBno055::resetPage1() {
  // Datasheet table 4-3, reset values.
  page1_.fill(0);
  page1_[addr(Reg::kPageId)] = 1;
  const std::pair<uint8_t, uint8_t> resets[] = {
      {0x08, 0x0D},  // ACC_Config: 4 g, 62.5 Hz, normal
      {0x09, 0x6D},  // MAG_Config: 20 Hz, regular, normal
      {0x0A, 0x38},  // GYR_Config_0: 2000 dps, 32 Hz
      {0x0B, 0x00},  // GYR_Config_1: normal
      {0x11, 0x14},  // ACC_AM_THRES
      {0x12, 0x03},  // ACC_INT_Settings
      {0x13, 0x0F},  // ACC_HG_DURATION
      {0x14, 0xC0},  // ACC_HG_THRES
      {0x15, 0x0A},  // ACC_NM_THRES
      {0x16, 0x0B},  // ACC_NM_SET
      {0x18, 0x01},  // GYR_HR_X_SET
      {0x19, 0x19},  // GYR_DUR_X
      {0x1A, 0x01},  // GYR_HR_Y_SET
      {0x1B, 0x19},  // GYR_DUR_Y
      {0x1C, 0x01},  // GYR_HR_Z_SET
      {0x1D, 0x19},  // GYR_DUR_Z
      {0x1E, 0x04},  // GYR_AM_THRES
      {0x1F, 0x0A},  // GYR_AM_SET
  };
  for (const auto& [reg, v] : resets) page1_[reg] = v;
  for (size_t i = 0; i < 16; ++i)
    page1_[kUniqueId + i] = static_cast<uint8_t>(options_.uniqueId >> (8 * (i % 8)) ^ (i >= 8 ? 0xA5 : 0));
}

void SimBno055::resetRegisters() {
  page0_.fill(0);
  page_ = 0;
  page0_[addr(Reg::kChipId)] = kChipIdValue;
  page0_[addr(Reg::kAccId)] = kAccIdValue;
  page0_[addr(Reg::kMagId)] = kMagIdValue;
  page0_[addr(Reg::kGyrId)] = kGyrIdValue;
  page0_[addr(Reg::kSwRevLsb)] = 0x11;
  page0_[addr(Reg::kSwRevMsb)] = 0x03;
  page0_[addr(Reg::kBlRevId)] = 0x15;
  page0_[addr(Reg::kUnitSel)] = kUnitSelReset;
  page0_[addr(Reg::kAxisMapConfig)] = 0x24;
  page0_[addr(Reg::kAxisMapSign)] = 0x00;
  // SIC matrix reset value: identity (0x4000 on the diagonal).
  for (size_t d : {0x44u, 0x4Cu, 0x54u}) page0_[d] = 0x40;
  std::span<uint8_t> s(page0_);
  writeS16Le(s, addr(Reg::kAccRadius), 1000);
  writeS16Le(s, addr(Reg::kMagRadius), 480);
  resetPage1();
  mode_ = requested_ = 0;
  switchDone_ = 0;
  selfTestUntil_ = 0;
  sysErr_ = 0;
  fix_ = Quat::Identity();
  fixPending_ = false;
  calib_.fill(0);
  stillSince_ = -1;
  lastModelT_ = INT64_MIN;
  longestStill_ = 0;
  accelPoses_.clear();
  magDirections_.clear();
  latch_.reset();
  shownIndex_ = INT64_MIN;
  frozenUntil_ = 0;
}

void SimBno055::startPowerOn(TimeNs now) {
  resetRegisters();
  nackUntil_ = std::max(nackUntil_, now + options_.powerOnTime);
  postUntil_ = nackUntil_ + options_.postTime;
  page0_[addr(Reg::kStResult)] = 0;  // POST not run yet
}

Status SimBno055::nack(const char* what) {
  ++stats_.nacks;
  return Error(ErrorCode::kUnavailable, std::string("sim-bno055 did not acknowledge ") + what);
}

uint8_t SimBno055::effectiveMode(TimeNs now) const { return now >= switchDone_ ? requested_ : mode_; }

bool SimBno055::configWritable(TimeNs now) const {
  return now >= switchDone_ && requested_ == static_cast<uint8_t>(OprMode::kConfig) && !postRunning(now) &&
         now >= selfTestUntil_;
}

void SimBno055::setSysError(SysErr e) { sysErr_ = static_cast<uint8_t>(e); }

void SimBno055::update(TimeNs now) {
  // Scenario faults that fired since the last transfer.
  const TimeNs simNow = now - options_.epoch;
  if (simNow > lastFaultCheck_) {
    for (const FaultEvent& f : scenario_.faultsBetween(lastFaultCheck_, simNow)) {
      switch (f.kind) {
        case FaultKind::kImuNackBurst: nackUntil_ = std::max(nackUntil_, now + f.duration); break;
        case FaultKind::kImuCorruptBytes: corruptPending_ += f.count; break;
        case FaultKind::kImuSelfReset:
          ++stats_.selfResets;
          startPowerOn(now);
          break;
        case FaultKind::kImuFrozenOutput: frozenUntil_ = std::max(frozenUntil_, now + f.duration); break;
        default: break;
      }
    }
    lastFaultCheck_ = simNow;
  }
  // Mode switch completion.
  if (now >= switchDone_ && mode_ != requested_) {
    mode_ = requested_;
    ++stats_.modeSwitches;
    if (isFusionMode(mode_)) {
      ++stats_.fusionStarts;
      // IMU and M4G have no absolute heading: the fusion starts at heading 0.
      fixPending_ = mode_ == static_cast<uint8_t>(OprMode::kImu) || mode_ == static_cast<uint8_t>(OprMode::kM4g);
      if (!fixPending_) fix_ = Quat::Identity();
    }
  }
  // POST ends with its result; a triggered self test with the configured one.
  if (postUntil_ > 0 && now >= postUntil_) {
    page0_[addr(Reg::kStResult)] = options_.selfTestResult & 0x0F;
    if ((options_.selfTestResult & 0x0F) != kStResultAllPassed) setSysError(SysErr::kSelfTestFailed);
    postUntil_ = 0;
  }
  if (selfTestUntil_ > 0 && now >= selfTestUntil_) {
    page0_[addr(Reg::kStResult)] = options_.selfTestResult & 0x0F;
    if ((options_.selfTestResult & 0x0F) != kStResultAllPassed) setSysError(SysErr::kSelfTestFailed);
    selfTestUntil_ = 0;
  }
  page0_[addr(Reg::kOprMode)] = mode_;
  page0_[addr(Reg::kSysErr)] = sysErr_;
  SysStatus status = SysStatus::kIdle;
  if (postRunning(now)) {
    const TimeNs left = postUntil_ - now;
    status = left > options_.postTime * 2 / 3 ? SysStatus::kInitPeripherals
             : left > options_.postTime / 3   ? SysStatus::kInitSystem
                                              : SysStatus::kSelfTest;
  } else if (now < selfTestUntil_) {
    status = SysStatus::kSelfTest;
  } else if (sysErr_ != 0) {
    status = SysStatus::kError;
  } else if (isFusionMode(mode_)) {
    status = SysStatus::kFusionRunning;
  } else if (mode_ != static_cast<uint8_t>(OprMode::kConfig)) {
    status = SysStatus::kRunningNoFusion;
  }
  page0_[addr(Reg::kSysStatus)] = static_cast<uint8_t>(status);
  // SYS_CLK_STATUS bit 0: 0 = free to configure the clock (CONFIG mode).
  page0_[addr(Reg::kSysClkStatus)] = mode_ == static_cast<uint8_t>(OprMode::kConfig) ? 0 : 1;
  refreshOutputs(now);
}

void SimBno055::corrupt(std::span<uint8_t> out) {
  // One-bit slip from a position inside the bytes that matter, as a missed
  // clock-stretch does: every later bit arrives one place early.
  const uint64_t n = corruptCounter_++;
  const size_t start = static_cast<size_t>(uniform01(scenario_.spec().seed, kStreamSimCorruption, n) *
                                           static_cast<double>(std::min<size_t>(out.size(), 14)));
  for (size_t i = start; i < out.size(); ++i) {
    const uint8_t next = i + 1 < out.size() ? out[i + 1] : 0xFF;
    out[i] = static_cast<uint8_t>(out[i] << 1 | next >> 7);
  }
  if (start < out.size()) out[start] |= 0x80;  // the stretched bit reads as 1 (SDA released)
  ++stats_.corruptedReads;
}

Status SimBno055::stretch(TimeNs now, bool dataRead) {
  TimeNs held = 0;
  if (postRunning(now) || now < selfTestUntil_ || now < switchDone_) held = kBusyStretch;
  else if (dataRead && latch_ && now - *latch_ < kLatchWindow) held = kLatchStretch;
  if (held == 0) return okStatus();
  ++stats_.clockStretches;
  stats_.longestStretch = std::max(stats_.longestStretch, held);
  if (options_.masterStretchLimit > 0 && held > options_.masterStretchLimit) {
    ++stats_.stretchTimeouts;
    return Error(ErrorCode::kTimeout, "sim-bno055 held SCL for " + std::to_string(held / 1000) +
                                          " us, longer than the master's clock-stretch limit");
  }
  return okStatus();
}

Status SimBno055::beginTransfer(uint8_t address, TimeNs now) {
  ++stats_.transfers;
  update(now);
  if (address != options_.address) return nack("its address (no device there)");
  if (resetLow_ || now < nackUntil_) return nack("(resetting or hung)");
  return okStatus();
}

Status SimBno055::readRegisters(uint8_t address, uint8_t reg, std::span<uint8_t> out) {
  std::lock_guard lock(mutex_);
  const TimeNs now = clock_.now();
  PAONAV_TRY(beginTransfer(address, now));
  PAONAV_TRY(stretch(now, page_ == 0 && reg <= addr(Reg::kCalibStat)));
  auto& regs = page_ == 0 ? page0_ : page1_;
  for (size_t i = 0; i < out.size(); ++i) {
    const size_t a = static_cast<size_t>(reg) + i;
    out[i] = a < regs.size() ? regs[a] : 0;
  }
  if (corruptPending_ > 0 && out.size() >= 2) {
    --corruptPending_;
    corrupt(out);
  }
  return okStatus();
}

Status SimBno055::writeRegisters(uint8_t address, uint8_t reg, std::span<const uint8_t> data) {
  std::lock_guard lock(mutex_);
  const TimeNs now = clock_.now();
  PAONAV_TRY(beginTransfer(address, now));
  PAONAV_TRY(stretch(now, false));
  for (size_t i = 0; i < data.size(); ++i) writeOne(now, static_cast<uint8_t>(reg + i), data[i]);
  page0_[addr(Reg::kSysErr)] = sysErr_;
  return okStatus();
}

void SimBno055::writePage1(TimeNs now, uint8_t reg, uint8_t value) {
  if (reg > kPage1Last) {
    ++stats_.droppedWrites;
    setSysError(SysErr::kRegisterAddressOutOfRange);
    return;
  }
  const bool writable = reg >= 0x08 && reg <= 0x1F && reg != 0x0E;  // 0x0E is reserved
  if (!writable) {  // UNIQUE_ID and reserved addresses
    ++stats_.droppedWrites;
    setSysError(SysErr::kRegisterWrite);
    return;
  }
  const bool anyMode = reg == kIntMsk || reg == kIntEn;
  if (postRunning(now) || (!anyMode && !configWritable(now))) {
    ++stats_.droppedWrites;
    return;
  }
  page1_[reg] = value;
}

void SimBno055::writeOprMode(TimeNs now, uint8_t value) {
  const uint8_t target = value & kOprModeMask;
  if (target > static_cast<uint8_t>(OprMode::kNdof)) {
    ++stats_.droppedWrites;
    setSysError(SysErr::kRegisterValueOutOfRange);
    return;
  }
  if (postRunning(now) || now < switchDone_ || now < selfTestUntil_) {
    ++stats_.droppedWrites;
    return;
  }
  sysErr_ = 0;  // an accepted mode write clears a reported error
  if (target == requested_) return;
  const bool toConfig = target == static_cast<uint8_t>(OprMode::kConfig);
  switchDone_ = now + (toConfig ? kModeToConfigTime : kConfigToModeTime);
  requested_ = target;
}

void SimBno055::writeSysTrigger(TimeNs now, uint8_t value) {
  if (postRunning(now)) {
    ++stats_.droppedWrites;
    return;
  }
  const bool config = configWritable(now);
  if (value & kTriggerRstSys) {
    if (!config) {
      // Stricter than the datasheet's silence: a reset outside CONFIG mode
      // is refused and reported, so a driver that relies on it is caught.
      ++stats_.droppedWrites;
      setSysError(SysErr::kRegisterWrite);
      return;
    }
    ++stats_.softResets;
    startPowerOn(now);
    return;
  }
  if (!config) {
    // CLK_SEL and SELF_TEST are configuration: CONFIG mode only.
    if (value & (kTriggerClkSel | kTriggerSelfTest)) {
      ++stats_.droppedWrites;
      setSysError(SysErr::kRegisterWrite);
    }
    return;  // RST_INT alone: nothing latched to clear in this model
  }
  page0_[addr(Reg::kSysTrigger)] = value & kTriggerClkSel;  // CLK_SEL stays; the rest self-clear
  if (value & kTriggerSelfTest) {
    ++stats_.selfTests;
    selfTestUntil_ = now + options_.selfTestTime;
    page0_[addr(Reg::kStResult)] = 0;
  }
}

void SimBno055::writeOne(TimeNs now, uint8_t reg, uint8_t value) {
  if (reg == addr(Reg::kPageId)) {
    page_ = value & 1;
    return;
  }
  if (page_ == 1) return writePage1(now, reg, value);
  if (reg == addr(Reg::kOprMode)) return writeOprMode(now, value);
  if (reg == addr(Reg::kSysTrigger)) return writeSysTrigger(now, value);
  if (reg > kPage0Last) {
    ++stats_.droppedWrites;
    setSysError(SysErr::kRegisterAddressOutOfRange);
    return;
  }
  if (!isPage0ConfigRegister(reg)) {  // identification, outputs, status: read-only
    ++stats_.droppedWrites;
    setSysError(SysErr::kRegisterWrite);
    return;
  }
  if (!configWritable(now)) {
    ++stats_.droppedWrites;
    return;
  }
  if (reg == addr(Reg::kPwrMode) && (value & 0x03) > 2) {
    ++stats_.droppedWrites;
    setSysError(SysErr::kRegisterValueOutOfRange);
    return;
  }
  if (reg == addr(Reg::kAxisMapConfig) || reg == addr(Reg::kAxisMapSign)) {
    // An invalid mapping is refused; the previous one stays.
    const uint8_t cfg = reg == addr(Reg::kAxisMapConfig) ? value : page0_[addr(Reg::kAxisMapConfig)];
    const uint8_t sgn = reg == addr(Reg::kAxisMapSign) ? value : page0_[addr(Reg::kAxisMapSign)];
    if (!AxisRemap::fromRegisters(cfg, sgn)) {
      ++stats_.droppedWrites;
      return;
    }
  }
  // The profile registers stay as written: the chip changes them only when
  // its own calibration of a sensor completes (applyChipOffsets).
  page0_[reg] = value;
}

std::optional<TimeNs> SimBno055::latchTime() const {
  std::lock_guard lock(mutex_);
  // A scenario clock glitch: the sample's time is wrong, not the sample.
  if (latch_) return *latch_ + scenario_.timestampGlitch(FaultKind::kImuTimestampGlitch, *latch_ - options_.epoch);
  return latch_;
}

Quat SimBno055::referenceFix() const {
  std::lock_guard lock(mutex_);
  return fix_;
}

SimCalibrationProgress SimBno055::calibrationProgress() const {
  std::lock_guard lock(mutex_);
  return {longestStill_, static_cast<int>(accelPoses_.size()), static_cast<int>(magDirections_.size())};
}

void SimBno055::setResetLine(bool high) {
  std::lock_guard lock(mutex_);
  const TimeNs now = clock_.now();
  if (!high && !resetLow_) {
    resetLow_ = true;
    resetRegisters();
  } else if (high && resetLow_) {
    resetLow_ = false;
    ++stats_.hardResets;
    // nRESET restarts the whole chip, its hung I2C engine included.
    corruptPending_ = 0;
    nackUntil_ = now;
    startPowerOn(now);
  }
}

void SimBno055::injectNackBurst(TimeNs duration) {
  std::lock_guard lock(mutex_);
  nackUntil_ = std::max(nackUntil_, clock_.now() + duration);
}

void SimBno055::injectCorruptReads(int count) {
  std::lock_guard lock(mutex_);
  corruptPending_ += count;
}

void SimBno055::injectSelfReset(bool quiet) {
  std::lock_guard lock(mutex_);
  ++stats_.selfResets;
  if (quiet) {
    resetRegisters();
    page0_[addr(Reg::kStResult)] = options_.selfTestResult & 0x0F;
  } else {
    startPowerOn(clock_.now());
  }
}

void SimBno055::injectFrozenOutput(TimeNs duration) {
  std::lock_guard lock(mutex_);
  frozenUntil_ = std::max(frozenUntil_, clock_.now() + duration);
}

void SimBno055::pokeRegister(int page, uint8_t reg, uint8_t value) {
  std::lock_guard lock(mutex_);
  (page == 0 ? page0_ : page1_)[reg & 0x7F] = value;
}

uint8_t SimBno055::peekRegister(int page, uint8_t reg) {
  std::lock_guard lock(mutex_);
  update(clock_.now());
  return (page == 0 ? page0_ : page1_)[reg & 0x7F];
}

SimBno055Stats SimBno055::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace paonav::marker::sim
