#pragma once
// Decoding of the BNO055 output registers into physical units, explicit
// little-endian, units chosen by the UNIT_SEL value the chip was given, and
// the sanity checks that catch corrupted transfers (the Raspberry Pi's I2C
// controller ignores clock stretching, so a byte can arrive shifted or as
// 0xFF without any error from the bus).

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "paonav/common/result.h"
#include "paonav/common/rotation.h"
#include "paonav/marker/bno055/registers.h"

namespace paonav::marker::bno055 {

// The data burst: GYR 0x14 .. CALIB_STAT 0x35 in one transfer.
inline constexpr uint8_t kDataBlockStart = addr(Reg::kGyrData);
inline constexpr size_t kDataBlockBytes = addr(Reg::kCalibStat) - addr(Reg::kGyrData) + 1;  // 34
// The status burst: SYS_STATUS 0x39 .. OPR_MODE 0x3D.
inline constexpr uint8_t kStatusBlockStart = addr(Reg::kSysStatus);
inline constexpr size_t kStatusBlockBytes = addr(Reg::kOprMode) - addr(Reg::kSysStatus) + 1;  // 5

using DataBlock = std::array<uint8_t, kDataBlockBytes>;
using StatusBlock = std::array<uint8_t, kStatusBlockBytes>;

// One decoded output set, in the chip's reported axes (after AXIS_MAP): that
// is frame I (DESIGN §2).
struct DecodedData {
  Quat qRI = Quat::Identity();  // R_R_I, normalised; rawNorm is before normalisation
  double rawNorm = 0;           // |q| of the raw registers / 2^14
  Vec3 angularRateI = Vec3::Zero();  // rad/s
  Vec3 gravityI = Vec3::Zero();      // m/s^2, +9.81 on the up axis
  double temperatureC = 0;
  CalibStatus calibration;
};

struct DecodedStatus {
  uint8_t sysStatus = 0;
  uint8_t sysError = 0;
  uint8_t unitSel = 0;
  uint8_t oprMode = 0;
};

// Raw register helpers, exposed for tests of known byte patterns.
// Quaternion registers (w, x, y, z) at offset `at` of `b`, scaled by 2^-14, not normalised.
Quat decodeQuaternionRaw(std::span<const uint8_t> b, size_t at);
// Gyro x/y/z registers -> rad/s, for the given UNIT_SEL.
Vec3 decodeGyro(std::span<const uint8_t> b, size_t at, uint8_t unitSel);
// Gravity (or acceleration) x/y/z -> m/s^2, for the given UNIT_SEL.
Vec3 decodeAcceleration(std::span<const uint8_t> b, size_t at, uint8_t unitSel);
// TEMP register -> degC, for the given UNIT_SEL.
double decodeTemperature(uint8_t raw, uint8_t unitSel);

DecodedData decodeData(const DataBlock& block, uint8_t unitSel);
DecodedStatus decodeStatus(const StatusBlock& block);

struct SanityLimits {
  double quatNormTolerance = 0.02;   // | |q| - 1 | allowed before normalising
  double gravityMinMps2 = 8.8;       // fused gravity magnitude band
  double gravityMaxMps2 = 10.8;
  double gravityAgreementDeg = 5.0;  // gravity vs R_R_I^T * up
  double maxRateRadPerS = 2000.0 * kRadPerDeg * 1.05;  // the gyro's full scale
};

// kCorrupt with the reason when the block cannot be a real fused output:
// quaternion norm off, gravity magnitude off, gravity direction disagreeing
// with the quaternion (both are computed by the same fusion), rate beyond
// full scale, or non-finite values.
Status checkSanity(const DecodedData& d, const SanityLimits& limits);

}  // namespace paonav::marker::bno055
