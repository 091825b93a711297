#pragma once
// The BNO055 calibration profile: the 22 bytes at 0x55..0x6A (accelerometer,
// magnetometer and gyroscope offsets, accelerometer and magnetometer radius),
// saved once the chip reports full calibration and written back after every
// reset so the fusion starts from known offsets (datasheet section 3.11.4).
//
// File format: a small TOML file, human readable, written atomically:
//   format = "paonav-bno055-profile-1"
//   acc_offset = [x, y, z]   # LSB as the chip stores them (int16)
//   mag_offset = [x, y, z]
//   gyr_offset = [x, y, z]
//   acc_radius = r
//   mag_radius = r

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>

#include "paonav/common/result.h"
#include "paonav/marker/bno055/registers.h"

namespace paonav::marker::bno055 {

struct CalibrationProfile {
  std::array<int16_t, 3> accOffset{};
  std::array<int16_t, 3> magOffset{};
  std::array<int16_t, 3> gyrOffset{};
  int16_t accRadius = 0;
  int16_t magRadius = 0;

  // Register bytes 0x55..0x6A, little-endian.
  std::array<uint8_t, kProfileBytes> toRegisters() const;
  static CalibrationProfile fromRegisters(std::span<const uint8_t> bytes);

  std::string toToml() const;
  static Result<CalibrationProfile> fromToml(std::string_view text, const std::string& source);
  bool operator==(const CalibrationProfile&) const = default;
};

// Atomic write (temp file, fsync, rename).
Status saveProfile(const std::filesystem::path& path, const CalibrationProfile& profile);
// kNotFound when the file does not exist; other errors name the file and key.
Result<CalibrationProfile> loadProfile(const std::filesystem::path& path);

}  // namespace paonav::marker::bno055
