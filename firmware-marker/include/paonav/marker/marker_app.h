#pragma once
// paonav-marker's loop: the BNO055 driver steps at the sensor's 100 Hz, each
// sample goes out as an ImuSample on topic "imu", a DeviceHealth on "health"
// every second, a register_app Command on "command" when the button is
// pressed; the LED shows the state and the control socket answers clock
// probes in the time the loop would otherwise sleep. Hardware or simulation
// is chosen by the options only: everything above the I2cBus / GpioChip
// seams is the same code.

#include <array>
#include <memory>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/transport.h"
#include "paonav/marker/bno055/bno055_driver.h"
#include "paonav/marker/control_server.h"
#include "paonav/marker/gpio/button.h"
#include "paonav/marker/gpio/sim_gpio.h"
#include "paonav/marker/gpio/status_led.h"
#include "paonav/marker/marker_options.h"
#include "paonav/marker/sim/sim_bno055.h"

namespace paonav::marker {

// Read-start lateness against the poll schedule, 10 us bins up to 20 ms.
class JitterStats {
 public:
  void add(TimeNs lateness);
  uint64_t count() const { return count_; }
  double percentileUs(double p) const;
  double maxUs() const { return static_cast<double>(max_) / 1e3; }
  std::string summary() const;

 private:
  static constexpr size_t kBins = 2001;
  std::array<uint64_t, kBins> bins_{};
  uint64_t count_ = 0;
  TimeNs max_ = 0;
};

class MarkerApp {
 public:
  static Result<std::unique_ptr<MarkerApp>> create(const MarkerOptions& options, const Clock& clock);

  // Runs until stopRequested() (SIGTERM/SIGINT). Errors only for what
  // cannot go on (a socket that died); device trouble is the driver's job.
  Status run();

  // With --gpio sim: press the simulated button (async-signal-safe; main
  // calls it from its SIGUSR1 handler so a demo can "press" the button).
  static void requestSimButtonPress();

  const std::string& publishEndpoint() const { return publisher_.endpoint(); }
  const std::string& controlEndpoint() const { return control_.endpoint(); }
  bno055::Bno055Driver& driver() { return *driver_; }
  sim::SimBno055* simChip() { return sim_; }
  gpio::SimGpioChip* simGpio() { return simGpio_; }
  const JitterStats& jitter() const { return jitter_; }
  uint64_t sessionId() const { return sessionId_; }
  TimeNs simEpoch() const { return epoch_; }

 private:
  MarkerApp(const MarkerOptions& options, const Clock& clock, Publisher pub, ControlServer control, uint64_t session);
  void publishSample(const bno055::Sample& s);
  void publishHealth(TimeNs now);
  void publishRegisterCommand();
  gpio::LedPattern ledPattern() const;
  void driveSimButton(TimeNs now);

  MarkerOptions options_;
  const Clock& clock_;
  uint64_t sessionId_;
  TimeNs epoch_ = 0;
  TimeNs startedAt_ = 0;
  std::unique_ptr<i2c::I2cBus> bus_;
  sim::SimBno055* sim_ = nullptr;
  std::unique_ptr<gpio::GpioChip> gpioChip_;
  gpio::SimGpioChip* simGpio_ = nullptr;
  std::unique_ptr<gpio::GpioOutput> resetLine_;
  std::unique_ptr<gpio::StatusLed> led_;
  std::unique_ptr<gpio::Button> button_;
  std::unique_ptr<bno055::Bno055Driver> driver_;
  Publisher publisher_;
  ControlServer control_;
  HeaderStamper imuStamper_;
  HeaderStamper healthStamper_;
  HeaderStamper commandStamper_;
  JitterStats jitter_;
  TimeNs nextHealth_ = 0;
  TimeNs lastHealth_ = 0;
  uint64_t samplesAtLastHealth_ = 0;
  uint64_t troubleAtLastHealth_ = 0;
  uint64_t lateSamples_ = 0;
  uint64_t buttonPresses_ = 0;
  uint64_t gpioErrors_ = 0;
  TimeNs simButtonReleaseAt_ = -1;
};

}  // namespace paonav::marker
