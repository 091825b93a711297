#pragma once
// The I2C seam: register-oriented transfers to a 7-bit device address. The
// BNO055 driver talks only to this interface; LinuxI2cBus puts it on
// /dev/i2c-N and SimBno055 answers it at register level.
//
// Error contract (both implementations): kUnavailable = the device did not
// acknowledge (NACK on address or data), kTimeout = the transfer did not
// complete (bus stuck, clock stretched too long), kIo = anything else the
// adapter reported (errno in Error::sysErrno). A failed transfer leaves
// `out` unspecified.

#include <cstdint>
#include <span>
#include <string>

#include "paonav/common/result.h"

namespace paonav::marker::i2c {

class I2cBus {
 public:
  virtual ~I2cBus() = default;
  // START, address+W, reg, data..., STOP. Registers auto-increment.
  virtual Status writeRegisters(uint8_t address, uint8_t reg, std::span<const uint8_t> data) = 0;
  // START, address+W, reg, repeated START, address+R, out.size() bytes, STOP.
  virtual Status readRegisters(uint8_t address, uint8_t reg, std::span<uint8_t> out) = 0;
  // "/dev/i2c-1", "sim": for logs and errors.
  virtual std::string describe() const = 0;

  Status writeRegister(uint8_t address, uint8_t reg, uint8_t value) {
    return writeRegisters(address, reg, std::span<const uint8_t>(&value, 1));
  }
  Result<uint8_t> readRegister(uint8_t address, uint8_t reg) {
    uint8_t v = 0;
    PAONAV_TRY(readRegisters(address, reg, std::span<uint8_t>(&v, 1)));
    return v;
  }
};

}  // namespace paonav::marker::i2c
