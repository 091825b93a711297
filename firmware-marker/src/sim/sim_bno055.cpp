#include "paonav/marker/sim/sim_bno055.h"

#include <algorithm>
#include <cmath>

#include "paonav/common/noise.h"

namespace paonav::marker::sim {
using namespace bno055;

namespace {

constexpr uint64_t kStreamSimCorruption = 40;
constexpr uint64_t kStreamSimOffsets = 41;

int16_t clampS16(double v) {
  return static_cast<int16_t>(std::clamp(std::lround(v), -32768L, 32767L));
}

void putVec(std::array<uint8_t, 128>& regs, Reg at, const Vec3& v) {
  std::span<uint8_t> s(regs);
  for (int i = 0; i < 3; ++i) writeS16Le(s, addr(at) + 2 * static_cast<size_t>(i), clampS16(v[i]));
}

bool isConfigRegister(uint8_t reg) {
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
  if (!options_.alreadyPowered) startPowerOn(now);
}

void SimBno055::resetRegisters() {
  page0_.fill(0);
  page1_.fill(0);
  page_ = 0;
  page0_[addr(Reg::kChipId)] = kChipIdValue;
  page0_[addr(Reg::kAccId)] = kAccIdValue;
  page0_[addr(Reg::kMagId)] = kMagIdValue;
  page0_[addr(Reg::kGyrId)] = kGyrIdValue;
  page0_[addr(Reg::kSwRevLsb)] = 0x11;
  page0_[addr(Reg::kSwRevMsb)] = 0x03;
  page0_[addr(Reg::kBlRevId)] = 0x15;
  page0_[addr(Reg::kStResult)] = kStResultAllPassed;
  page0_[addr(Reg::kUnitSel)] = kUnitSelReset;
  page0_[addr(Reg::kAxisMapConfig)] = 0x24;
  page0_[addr(Reg::kAxisMapSign)] = 0x00;
  // SIC matrix reset value: identity (0x4000 on the diagonal).
  for (size_t d : {0x44u, 0x4Cu, 0x54u}) page0_[d] = 0x40;
  std::span<uint8_t> s(page0_);
  writeS16Le(s, addr(Reg::kAccRadius), 1000);
  writeS16Le(s, addr(Reg::kMagRadius), 480);
  page1_[addr(Reg::kPageId)] = 1;
  page1_[0x08] = 0x0D;  // ACC_Config
  page1_[0x09] = 0x6D;  // MAG_Config
  page1_[0x0A] = 0x38;  // GYR_Config_0
  mode_ = requested_ = 0;
  switchDone_ = 0;
  fusionTime_ = 0;
  fusionSince_ = -1;
  profileRestored_ = false;
  latch_.reset();
  shownIndex_ = INT64_MIN;
  frozenUntil_ = 0;
}

void SimBno055::startPowerOn(TimeNs now) {
  resetRegisters();
  nackUntil_ = std::max(nackUntil_, now + options_.powerOnTime);
}

Status SimBno055::nack(const char* what) {
  ++stats_.nacks;
  return Error(ErrorCode::kUnavailable, std::string("sim-bno055 did not acknowledge ") + what);
}

uint8_t SimBno055::effectiveMode(TimeNs now) const { return now >= switchDone_ ? requested_ : mode_; }

bool SimBno055::configWritable(TimeNs now) const {
  return now >= switchDone_ && requested_ == static_cast<uint8_t>(OprMode::kConfig);
}

void SimBno055::update(TimeNs now) {
  // Scenario faults that fired since the last transfer.
  const TimeNs simNow = now - options_.epoch;
  if (simNow > lastFaultCheck_) {
    for (const FaultEvent& f : scenario_.faultsBetween(lastFaultCheck_, simNow)) {
      switch (f.kind) {
        case FaultKind::kImuNackBurst:
          nackUntil_ = std::max(nackUntil_, now + f.duration);
          break;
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
  }
  const bool fusing = isFusionMode(mode_);
  if (fusing && fusionSince_ < 0) fusionSince_ = std::max(switchDone_, TimeNs{0});
  if (!fusing && fusionSince_ >= 0) {
    fusionTime_ += now - fusionSince_;
    fusionSince_ = -1;
  }
  page0_[addr(Reg::kOprMode)] = mode_;
  page0_[addr(Reg::kSysStatus)] = static_cast<uint8_t>(fusing ? SysStatus::kFusionRunning : SysStatus::kIdle);
  refreshOutputs(now);
}

void SimBno055::refreshOutputs(TimeNs now) {
  if (!isFusionMode(mode_)) {
    // CONFIG mode: output data reset to zero, fusion halted.
    std::fill(page0_.begin() + addr(Reg::kAccData), page0_.begin() + addr(Reg::kCalibStat) + 1, uint8_t{0});
    latch_.reset();
    shownIndex_ = INT64_MIN;
    return;
  }
  if (now < frozenUntil_ && latch_) return;  // registers stop updating
  const TimeNs simNow = now - options_.epoch;
  const ImuReading r = scenario_.imuReading(simNow);
  if (r.index == shownIndex_) return;
  shownIndex_ = r.index;
  latch_ = options_.epoch + r.t;  // the scenario's sample time, exact in integer ns

  const uint8_t unitSel = page0_[addr(Reg::kUnitSel)];
  auto remap = AxisRemap::fromRegisters(page0_[addr(Reg::kAxisMapConfig)], page0_[addr(Reg::kAxisMapSign)]);
  const Mat3 mc = remap ? remap->matrix() : Mat3::Identity();
  const Mat3 mm = options_.mounting.matrix();
  const Mat3 vecMap = mc * mm.transpose();  // v_out = M_c M_m^T v_I
  // A left-handed remap cannot be applied to a rotation; the fusion output
  // then uses the proper rotation -M_c (what the chip does is undocumented).
  const Mat3 mcProper = mc.determinant() > 0 ? mc : Mat3(-mc);
  const Mat3 rOut = r.qRI.toRotationMatrix() * mm * mcProper.transpose();
  Quat q(rOut);
  q = q.w() < 0 ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q;

  std::span<uint8_t> s(page0_);
  writeS16Le(s, addr(Reg::kQuaData) + 0, clampS16(q.w() * kQuatLsbPerUnit));
  writeS16Le(s, addr(Reg::kQuaData) + 2, clampS16(q.x() * kQuatLsbPerUnit));
  writeS16Le(s, addr(Reg::kQuaData) + 4, clampS16(q.y() * kQuatLsbPerUnit));
  writeS16Le(s, addr(Reg::kQuaData) + 6, clampS16(q.z() * kQuatLsbPerUnit));
  const Vec3 rate = vecMap * r.angularRateI;  // rad/s
  putVec(page0_, Reg::kGyrData, (unitSel & kUnitGyrRps) ? Vec3(rate * kGyrLsbPerRps) : Vec3(rate * kDegPerRad * kGyrLsbPerDps));
  const Vec3 g = vecMap * r.gravityI;  // m/s^2
  const Vec3 gRaw = (unitSel & kUnitAccMg) ? Vec3(g / 9.80665e-3) : Vec3(g * kAccLsbPerMps2);
  putVec(page0_, Reg::kGrvData, gRaw);
  putVec(page0_, Reg::kAccData, gRaw);  // a still-ish body: accelerometer ~ gravity
  putVec(page0_, Reg::kLiaData, Vec3::Zero());
  // Euler and magnetometer outputs are not modelled (paonav reads neither).
  const double tc = scenario_.spec().imu.temperatureC;
  page0_[addr(Reg::kTemp)] = static_cast<uint8_t>(static_cast<int8_t>(
      (unitSel & kUnitTempF) ? std::lround((tc * 9.0 / 5.0 + 32.0) * kTempLsbPerDegF) : std::lround(tc)));

  // Calibration progress over accumulated fusion time.
  const double settle = scenario_.spec().imu.calibrationSettleS * (profileRestored_ ? 0.5 : 1.0);
  const double elapsed = nsToSec(fusionTime_ + (fusionSince_ >= 0 ? now - fusionSince_ : 0));
  auto level = [&](double fraction) -> uint8_t {
    if (settle <= 0) return 3;
    return static_cast<uint8_t>(std::min(3.0, std::floor(3.0 * elapsed / (settle * fraction))));
  };
  CalibStatus cs;
  cs.gyroscope = level(0.3);
  cs.accelerometer = level(0.7);
  cs.system = level(1.0);
  const bool ndof = mode_ == static_cast<uint8_t>(OprMode::kNdof) || mode_ == static_cast<uint8_t>(OprMode::kNdofFmcOff);
  cs.magnetometer = ndof ? level(1.0) : 0;
  page0_[addr(Reg::kCalibStat)] = cs.toByte();
  if (cs.full(mode_)) {
    // Converged: the profile registers hold the chip's own offsets.
    const auto bytes = trueProfile_.toRegisters();
    std::copy(bytes.begin(), bytes.end(), page0_.begin() + addr(Reg::kAccOffset));
  }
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
  for (size_t i = 0; i < data.size(); ++i) writeOne(now, static_cast<uint8_t>(reg + i), data[i]);
  return okStatus();
}

void SimBno055::writeOne(TimeNs now, uint8_t reg, uint8_t value) {
  if (reg == addr(Reg::kPageId)) {
    page_ = value & 1;
    return;
  }
  if (page_ == 1) {
    if (configWritable(now) && reg < page1_.size()) page1_[reg] = value;
    else ++stats_.droppedWrites;
    return;
  }
  if (reg == addr(Reg::kOprMode)) {
    const uint8_t target = value & kOprModeMask;
    if (now < switchDone_ || target == requested_) {
      if (target != requested_) ++stats_.droppedWrites;
      return;
    }
    const bool toConfig = target == static_cast<uint8_t>(OprMode::kConfig);
    switchDone_ = now + (toConfig ? kModeToConfigTime : kConfigToModeTime);
    requested_ = target;
    return;
  }
  if (reg == addr(Reg::kSysTrigger)) {
    if (value & kTriggerRstSys) {
      ++stats_.softResets;
      startPowerOn(now);
      return;
    }
    if (configWritable(now)) page0_[reg] = value & kTriggerClkSel;  // CLK_SEL is kept; the rest self-clear
    return;
  }
  if (!isConfigRegister(reg) || !configWritable(now)) {
    ++stats_.droppedWrites;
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
  page0_[reg] = value;
  if (reg >= addr(Reg::kAccOffset) && reg < addr(Reg::kAccOffset) + kProfileBytes) {
    // A restored profile close to the chip's own offsets speeds calibration up.
    const auto cur = CalibrationProfile::fromRegisters(
        std::span<const uint8_t>(page0_).subspan(addr(Reg::kAccOffset), kProfileBytes));
    auto near = [](const std::array<int16_t, 3>& a, const std::array<int16_t, 3>& b) {
      for (size_t i = 0; i < 3; ++i)
        if (std::abs(a[i] - b[i]) > 2) return false;
      return true;
    };
    profileRestored_ = near(cur.accOffset, trueProfile_.accOffset) && near(cur.gyrOffset, trueProfile_.gyrOffset) &&
                       near(cur.magOffset, trueProfile_.magOffset);
  }
}

std::optional<TimeNs> SimBno055::latchTime() const {
  std::lock_guard lock(mutex_);
  return latch_;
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
  if (quiet) resetRegisters();
  else startPowerOn(clock_.now());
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
