#pragma once
// I2cBus on Linux i2c-dev (/dev/i2c-N): one combined I2C_RDWR transaction
// per register read (write of the register address, repeated start, read),
// so no other master can slip in between, and the adapter's own timeout and
// retry count set with I2C_TIMEOUT / I2C_RETRIES.
//
// Raspberry Pi note: the BCM2835/2711 hardware controller mishandles the
// BNO055's clock stretching; reads then come back corrupted without an error.
// The driver's sanity checks catch that; deploy/marker/README.md gives the
// i2c-gpio overlay or low-baud-rate workaround.

#include <cstdint>
#include <memory>
#include <string>

#include "paonav/marker/i2c/i2c_bus.h"

namespace paonav::marker::i2c {

struct LinuxI2cOptions {
  int timeoutMs = 20;   // adapter timeout per transfer (kernel unit: 10 ms, rounded up)
  int retries = 0;      // adapter retries on arbitration loss; the driver retries itself
};

// errno from an i2c-dev ioctl -> the seam's error codes; `what` names the
// transfer ("reading 0x28 reg 0x20 on /dev/i2c-1").
Error i2cErrnoError(int err, const std::string& what);

class LinuxI2cBus final : public I2cBus {
 public:
  // Opens the adapter, checks it can do plain I2C (I2C_FUNC_I2C, needed for
  // I2C_RDWR; SMBus-only adapters are refused) and sets timeout and retries.
  static Result<std::unique_ptr<LinuxI2cBus>> open(const std::string& path, const LinuxI2cOptions& options = {});
  ~LinuxI2cBus() override;
  LinuxI2cBus(const LinuxI2cBus&) = delete;
  LinuxI2cBus& operator=(const LinuxI2cBus&) = delete;

  Status writeRegisters(uint8_t address, uint8_t reg, std::span<const uint8_t> data) override;
  Status readRegisters(uint8_t address, uint8_t reg, std::span<uint8_t> out) override;
  std::string describe() const override { return path_; }

 private:
  LinuxI2cBus(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_ = -1;
  std::string path_;
};

}  // namespace paonav::marker::i2c
