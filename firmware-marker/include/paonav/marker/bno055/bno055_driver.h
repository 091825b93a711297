#pragma once
// The BNO055 driver: a non-blocking state machine in the manner of PX4's
// Bosch drivers. step() does a bounded amount of work (a few transfers and
// at most the datasheet's 19 + 7 ms mode switch) and returns at most one
// sample; the caller sleeps until nextStepTime() and keeps serving its
// sockets in between. Nothing here throws or exits.
//
//   kReset ---(650 ms power-on)---> kWaitChipId --(0xA0)--> kConfigure --> kStreaming
//     ^                                  |                      |              |
//     |         (no answer in time)      v                      v (fails)      | errors, frozen,
//     +------------- kRecover <----------+----------------------+--------------+ self-reset, mismatch
//
// Configure writes a register table (PAGE_ID, PWR_MODE, UNIT_SEL, TEMP_SOURCE,
// AXIS_MAP_CONFIG/SIGN, CLK_SEL, calibration profile) in CONFIG mode, reads
// every entry back, then selects the fusion mode and checks that it took.
// While streaming, SYS_STATUS/SYS_ERR/OPR_MODE are read with every sample
// (a chip that reset itself shows CONFIG mode and idle status) and the whole
// table is re-verified every second.
//
// Recovery escalates: a burst of failed reads first waits for the chip to
// answer again (a self-reset takes the 650 ms power-on); if it stays silent,
// soft reset (SYS_TRIGGER RST_SYS), then hard reset (nRESET pulse, if a line
// is wired), then retries with exponential backoff. Every step is counted.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/marker/bno055/axis_remap.h"
#include "paonav/marker/bno055/calibration_profile.h"
#include "paonav/marker/bno055/sample_decoder.h"
#include "paonav/marker/gpio/gpio.h"
#include "paonav/marker/i2c/i2c_bus.h"

namespace paonav::marker::bno055 {

enum class DriverState { kReset, kWaitChipId, kConfigure, kStreaming, kRecover, kBackoff };
const char* driverStateName(DriverState s);

struct DriverOptions {
  uint8_t address = kAddressLow;
  OprMode mode = OprMode::kImu;           // IMUPLUS: no magnetometer (the OR distorts it)
  AxisRemap remap;                        // board mounting, see axis_remap.h
  bool externalCrystal = false;           // SYS_TRIGGER CLK_SEL: board has a 32.768 kHz crystal
  double rateHz = kFusionRateHz;          // polling rate = fusion output rate
  // Polls happen at anchor + k / rate + phase (CLOCK ns). With the simulated
  // chip the anchor is the sim epoch, so every poll lands just after a latch.
  TimeNs pollAnchor = 0;
  TimeNs pollPhase = 3 * kNsPerMs;
  TimeNs powerOnTime = kPowerOnResetTime;
  TimeNs bootTimeout = 1500 * kNsPerMs;   // after a reset: chip id must answer by then
  TimeNs resetPulse = 1 * kNsPerMs;       // nRESET low time (datasheet minimum 20 ns)
  int maxReadRetries = 3;                 // re-reads of one sample after a failed sanity check
  int errorThreshold = 5;                 // consecutive failed samples before recovery
  TimeNs frozenTimeout = 200 * kNsPerMs;  // identical output this long = frozen fusion
  TimeNs verifyInterval = 1000 * kNsPerMs;
  TimeNs maxBackoff = 5000 * kNsPerMs;
  SanityLimits sanity;
  // Calibration profile file: restored at start if present, saved when the
  // chip first reports full calibration. Empty: no file.
  std::filesystem::path profilePath;
  // Where a sample's latch time comes from. The simulated chip provides the
  // exact scenario latch time; the real chip gives none (see below).
  std::function<std::optional<TimeNs>()> latchTime;
  // Without latchTime (the real chip): capture time = read start minus this
  // estimate of the sample's age (the phase tracking keeps the read within
  // ~2 ms after the latch).
  TimeNs latchAgeEstimate = 1 * kNsPerMs;
};

struct Sample {
  TimeNs captureTimeNs = 0;   // CLOCK_MONOTONIC ns the output was latched
  TimeNs readTimeNs = 0;      // start of the read transfer
  TimeNs scheduledNs = 0;     // when the poll was due (jitter = read - scheduled)
  DecodedData data;           // in I (after AXIS_MAP)
  DecodedStatus status;
  uint32_t readRetries = 0;
};

// Counter names as published in DeviceHealth.counters.
struct DriverCounters {
  uint64_t samples = 0;
  uint64_t i2cErrors = 0;
  uint64_t i2cNacks = 0;
  uint64_t i2cTimeouts = 0;
  uint64_t corruptReads = 0;
  uint64_t readRetries = 0;
  uint64_t droppedSamples = 0;   // polls that produced no sample (errors, corruption)
  uint64_t duplicateReads = 0;   // output had not changed since the last poll
  uint64_t softResets = 0;
  uint64_t hardResets = 0;
  uint64_t selfResets = 0;
  uint64_t recoveries = 0;       // returns to streaming after a fault
  uint64_t configFailures = 0;
  uint64_t configMismatches = 0; // periodic verification found a register changed
  uint64_t frozenOutputs = 0;
  uint64_t bootTimeouts = 0;
  uint64_t profileSaves = 0;
  uint64_t profileRestores = 0;
  std::map<std::string, uint64_t> named() const;
};

class Bno055Driver {
 public:
  // `nReset` (logical active = reset asserted) may be null: no hard reset.
  Bno055Driver(i2c::I2cBus& bus, const Clock& clock, DriverOptions options, gpio::GpioOutput* nReset = nullptr);

  // One bounded piece of work; a sample when one was read.
  std::optional<Sample> step();
  // When step() wants to run next (CLOCK ns).
  TimeNs nextStepTime() const { return next_; }

  DriverState state() const { return state_; }
  const DriverCounters& counters() const { return counters_; }
  // Last error or notable event, empty if none.
  const std::string& lastEvent() const { return lastEvent_; }
  CalibStatus calibration() const { return calibration_; }
  double temperatureC() const { return temperatureC_; }
  bool streaming() const { return state_ == DriverState::kStreaming; }
  // A fault is open: the driver is resetting, waiting or reconfiguring after an error.
  bool recovering() const { return recovering_; }
  // Last time a fault was detected and when streaming resumed after it.
  TimeNs lastFaultTime() const { return faultAt_; }
  TimeNs lastRecoveryTime() const { return recoveredAt_; }
  // Profile the driver restores after each reset (file or last read), if any.
  const std::optional<CalibrationProfile>& profile() const { return profile_; }
  const DriverOptions& options() const { return options_; }
  // Chip identification read at the last successful boot.
  std::string chipInfo() const { return chipInfo_; }

 private:
  struct TableEntry {
    Reg reg;
    uint8_t value;
    uint8_t mask;
  };
  std::vector<TableEntry> configTable() const;

  void enter(DriverState s, TimeNs now, TimeNs wakeAt);
  void fault(TimeNs now, const std::string& why, DriverState next);
  void stepReset(TimeNs now);
  void stepWaitChipId(TimeNs now);
  void stepConfigure(TimeNs now);
  std::optional<Sample> stepStreaming(TimeNs now);
  void stepRecover(TimeNs now);
  void escalate(TimeNs now, const std::string& why);

  Status write(Reg reg, uint8_t value);
  Status writeBlock(Reg reg, std::span<const uint8_t> data);
  Status read(Reg reg, std::span<uint8_t> out);
  Result<uint8_t> read(Reg reg);
  Status setMode(OprMode mode);
  Status configure();
  Status verifyTable();
  // nullopt inside: the output had not changed since the last read.
  Result<std::optional<Sample>> readSample(TimeNs scheduled);
  enum class StatusCheck { kGood, kUnknown, kHandled };
  // Reads SYS_STATUS..OPR_MODE; on a confirmed bad status starts the fault handling.
  StatusCheck checkStatus(TimeNs now, DecodedStatus* out);
  void saveProfileNow();
  TimeNs nextPollAfter(TimeNs now) const;
  void shiftPhase(TimeNs dt);
  void countError(const Error& e);

  i2c::I2cBus& bus_;
  const Clock& clock_;
  DriverOptions options_;
  gpio::GpioOutput* nReset_;
  TimeNs period_;

  DriverState state_ = DriverState::kReset;
  TimeNs next_ = 0;
  TimeNs stateSince_ = 0;
  TimeNs deadline_ = 0;
  int escalation_ = 0;       // 0 wait for chip, 1 soft reset, 2 hard reset, 3+ backoff cycles
  bool resetIssued_ = false; // a reset is in flight (WaitChipId knows why it waits)
  bool recovering_ = false;  // a fault is open; the next streaming start counts as recovery
  int consecutiveFailures_ = 0;
  DataBlock lastBlock_{};
  bool haveLastBlock_ = false;
  bool lastPollOnTime_ = false;
  TimeNs phaseAdjust_ = 0;
  TimeNs lastChange_ = 0;
  TimeNs nextVerify_ = 0;
  TimeNs scheduled_ = 0;
  bool profileSaved_ = false;
  bool profileSavePending_ = false;
  std::optional<CalibrationProfile> profile_;
  CalibStatus calibration_;
  double temperatureC_ = 0;
  std::string lastEvent_;
  std::string chipInfo_;
  TimeNs faultAt_ = 0;
  TimeNs recoveredAt_ = 0;
  DriverCounters counters_;
};

}  // namespace paonav::marker::bno055
