#pragma once
// A simulated BNO055 behind the I2cBus seam, answering at register level as
// the datasheet (BST-BNO055-DS000) describes, so the real driver runs
// against it unchanged:
//  - identification: CHIP_ID 0xA0, ACC/MAG/GYR ids 0xFB/0x32/0x0F, SW 0x0311;
//  - PAGE_ID 0x07 selects page 0 / 1 (page 1 is stored, not modelled);
//  - OPR_MODE 0x3D: CONFIG -> fusion mode takes 7 ms, fusion -> CONFIG 19 ms;
//    while switching, OPR_MODE still reads the old mode and writes to other
//    registers are dropped, so a driver that does not wait fails verification;
//  - configuration registers (UNIT_SEL, PWR_MODE, TEMP_SOURCE, AXIS_MAP_*,
//    calibration profile 0x55..0x6A, CLK_SEL) are writable in CONFIG mode
//    only; in CONFIG mode every output register reads 0;
//  - SYS_TRIGGER RST_SYS, a self-reset and nRESET restart the chip: every
//    transfer NACKs for the power-on time (650 ms), then the reset values;
//  - outputs follow UNIT_SEL (gyro 1/16 dps or 1/900 rad/s, gravity 1/100
//    m/s^2 or 1 mg, temperature degC or 2 LSB/degF), quaternion 2^14 LSB,
//    all little-endian, refreshed at the scenario's IMU rate (100 Hz);
//  - CALIB_STAT rises over the scenario's calibration settle time (gyro
//    first, then accelerometer, then system; magnetometer only in NDOF); a
//    restored profile equal to the chip's own offsets halves the settle time.
//
// Frames. The scenario's IMU frame I is, by definition (DESIGN §2), the
// chip's axes after the axis remap that matches the board's mounting. The
// simulated die's physical axes S relate to I by that mounting remap M_m
// (options.mounting, default identity = placement P1): v_I = M_m v_S. With the
// remap M_c the driver writes to AXIS_MAP_CONFIG/SIGN the chip reports
//   vectors     v_out = M_c v_S = M_c M_m^T v_I
//   orientation R_R_out = R_R_I M_m M_c^T
// so the driver's output is the scenario's I exactly when its configured
// remap equals the mounting, and visibly wrong otherwise.
//
// Faults: the scenario's kImuNackBurst / kImuCorruptBytes / kImuSelfReset /
// kImuFrozenOutput events fire at their scenario times, and tests inject the
// same on demand. A NACK burst models the chip's I2C engine hanging: it ends
// after its duration or at an nRESET pulse. Corrupted reads model the Pi's
// clock-stretching bug: the bytes from a random position slip by one bit.

#include <array>
#include <cstdint>
#include <mutex>
#include <optional>

#include "paonav/common/clock.h"
#include "paonav/common/scenario.h"
#include "paonav/marker/bno055/axis_remap.h"
#include "paonav/marker/bno055/calibration_profile.h"
#include "paonav/marker/bno055/registers.h"
#include "paonav/marker/i2c/i2c_bus.h"

namespace paonav::marker::sim {

struct SimBno055Options {
  uint8_t address = bno055::kAddressLow;
  bno055::AxisRemap mounting;        // M_m: physical die axes -> I
  TimeNs epoch = 0;                  // CLOCK value of scenario time 0
  TimeNs powerOnTime = bno055::kPowerOnResetTime;
  // true: the chip was powered long ago and answers at once; false: it is
  // powering up now (NACKs for powerOnTime).
  bool alreadyPowered = true;
};

struct SimBno055Stats {
  uint64_t transfers = 0;
  uint64_t nacks = 0;
  uint64_t corruptedReads = 0;
  uint64_t droppedWrites = 0;   // writes refused (wrong mode, switching, read-only)
  uint64_t softResets = 0;
  uint64_t hardResets = 0;
  uint64_t selfResets = 0;
  uint64_t modeSwitches = 0;
};

class SimBno055 final : public i2c::I2cBus {
 public:
  SimBno055(Scenario scenario, const Clock& clock, SimBno055Options options = {});

  Status writeRegisters(uint8_t address, uint8_t reg, std::span<const uint8_t> data) override;
  Status readRegisters(uint8_t address, uint8_t reg, std::span<uint8_t> out) override;
  std::string describe() const override { return "sim-bno055"; }

  // The CLOCK time the sample now in the output registers was latched
  // (epoch + scenario sample time); nullopt when no fusion output is shown.
  std::optional<TimeNs> latchTime() const;

  // nRESET (active low): low holds the chip in reset, the rising edge starts
  // its power-on. Wire a simulated GPIO output here.
  void setResetLine(bool high);

  // Fault injection, now (CLOCK time of the given clock).
  void injectNackBurst(TimeNs duration);
  void injectCorruptReads(int count);
  // A spontaneous reset: back to the reset values in CONFIG mode, after the
  // power-on NACK period unless `quiet` (then it answers at once).
  void injectSelfReset(bool quiet = false);
  void injectFrozenOutput(TimeNs duration);
  // Overwrites one register as a glitch would (bypasses every rule).
  void pokeRegister(int page, uint8_t reg, uint8_t value);
  // Reads a register without a bus transfer (for tests); time-driven state
  // (mode switches, scenario faults) is brought up to date first.
  uint8_t peekRegister(int page, uint8_t reg);

  // The offsets the chip converges to (its "true" calibration).
  bno055::CalibrationProfile trueProfile() const { return trueProfile_; }
  SimBno055Stats stats() const;
  const Scenario& scenario() const { return scenario_; }

 private:
  void resetRegisters();
  void startPowerOn(TimeNs now);
  void update(TimeNs now);
  void refreshOutputs(TimeNs now);
  void writeOne(TimeNs now, uint8_t reg, uint8_t value);
  bool configWritable(TimeNs now) const;
  uint8_t effectiveMode(TimeNs now) const;
  void corrupt(std::span<uint8_t> out);
  Status nack(const char* what);
  // What every transfer does first (mutex held): count it, advance the chip
  // to `now`, and NACK when the address is wrong or the chip is resetting/hung.
  Status beginTransfer(uint8_t address, TimeNs now);

  Scenario scenario_;
  const Clock& clock_;
  SimBno055Options options_;
  bno055::CalibrationProfile trueProfile_;

  mutable std::mutex mutex_;
  std::array<uint8_t, 128> page0_{};
  std::array<uint8_t, 128> page1_{};
  uint8_t page_ = 0;
  TimeNs nackUntil_ = 0;          // power-on or NACK burst
  bool resetLow_ = false;
  int corruptPending_ = 0;
  uint64_t corruptCounter_ = 0;
  TimeNs frozenUntil_ = 0;
  // Mode switching: mode_ is in effect, requested_ takes over at switchDone_.
  uint8_t mode_ = 0;
  uint8_t requested_ = 0;
  TimeNs switchDone_ = 0;
  // Calibration progress: fusion time accumulated since the last reset.
  TimeNs fusionTime_ = 0;
  TimeNs fusionSince_ = -1;
  bool profileRestored_ = false;
  std::optional<TimeNs> latch_;
  int64_t shownIndex_ = INT64_MIN;
  TimeNs lastFaultCheck_ = 0;  // scenario time
  SimBno055Stats stats_;
};

}  // namespace paonav::marker::sim
