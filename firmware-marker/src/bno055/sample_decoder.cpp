#include "paonav/marker/bno055/sample_decoder.h"

#include <cmath>
#include <sstream>

namespace paonav::marker::bno055 {

Quat decodeQuaternionRaw(std::span<const uint8_t> b, size_t at) {
  return Quat(readS16Le(b, at) / kQuatLsbPerUnit, readS16Le(b, at + 2) / kQuatLsbPerUnit,
              readS16Le(b, at + 4) / kQuatLsbPerUnit, readS16Le(b, at + 6) / kQuatLsbPerUnit);
}

Vec3 decodeGyro(std::span<const uint8_t> b, size_t at, uint8_t unitSel) {
  const Vec3 raw(readS16Le(b, at), readS16Le(b, at + 2), readS16Le(b, at + 4));
  if (unitSel & kUnitGyrRps) return raw / kGyrLsbPerRps;
  return raw / kGyrLsbPerDps * kRadPerDeg;
}

Vec3 decodeAcceleration(std::span<const uint8_t> b, size_t at, uint8_t unitSel) {
  const Vec3 raw(readS16Le(b, at), readS16Le(b, at + 2), readS16Le(b, at + 4));
  if (unitSel & kUnitAccMg) return raw / kAccLsbPerMg * 9.80665e-3;
  return raw / kAccLsbPerMps2;
}

double decodeTemperature(uint8_t raw, uint8_t unitSel) {
  const double v = static_cast<int8_t>(raw);
  if (unitSel & kUnitTempF) return (v / kTempLsbPerDegF - 32.0) * 5.0 / 9.0;
  return v;
}

DecodedData decodeData(const DataBlock& block, uint8_t unitSel) {
  const std::span<const uint8_t> b(block);
  auto off = [](Reg r) { return static_cast<size_t>(addr(r) - kDataBlockStart); };
  DecodedData d;
  const Quat raw = decodeQuaternionRaw(b, off(Reg::kQuaData));
  d.rawNorm = raw.norm();
  d.qRI = d.rawNorm > 1e-9 ? raw.normalized() : Quat::Identity();
  d.angularRateI = decodeGyro(b, off(Reg::kGyrData), unitSel);
  d.gravityI = decodeAcceleration(b, off(Reg::kGrvData), unitSel);
  d.temperatureC = decodeTemperature(b[off(Reg::kTemp)], unitSel);
  d.calibration = CalibStatus::fromByte(b[off(Reg::kCalibStat)]);
  return d;
}

DecodedStatus decodeStatus(const StatusBlock& block) {
  auto at = [&](Reg r) { return block[static_cast<size_t>(addr(r) - kStatusBlockStart)]; };
  return {at(Reg::kSysStatus), at(Reg::kSysErr), at(Reg::kUnitSel),
          static_cast<uint8_t>(at(Reg::kOprMode) & kOprModeMask)};
}

Status checkSanity(const DecodedData& d, const SanityLimits& limits) {
  std::ostringstream why;
  if (!std::isfinite(d.rawNorm) || std::abs(d.rawNorm - 1.0) > limits.quatNormTolerance) {
    why << "quaternion norm " << d.rawNorm << " (expected 1 +- " << limits.quatNormTolerance << ")";
    return Error(ErrorCode::kCorrupt, why.str());
  }
  const double g = d.gravityI.norm();
  if (!(g >= limits.gravityMinMps2 && g <= limits.gravityMaxMps2)) {
    why << "gravity magnitude " << g << " m/s^2";
    return Error(ErrorCode::kCorrupt, why.str());
  }
  // R frame: z up. The fused gravity is +g along up, expressed in I.
  const Vec3 upInI = d.qRI.conjugate() * Vec3::UnitZ();
  const double cosAngle = std::clamp(upInI.dot(d.gravityI / g), -1.0, 1.0);
  const double angleDeg = std::acos(cosAngle) * kDegPerRad;
  if (angleDeg > limits.gravityAgreementDeg) {
    why << "gravity disagrees with the quaternion by " << angleDeg << " deg";
    return Error(ErrorCode::kCorrupt, why.str());
  }
  if (!d.angularRateI.allFinite() || d.angularRateI.cwiseAbs().maxCoeff() > limits.maxRateRadPerS) {
    why << "angular rate beyond full scale";
    return Error(ErrorCode::kCorrupt, why.str());
  }
  return okStatus();
}

}  // namespace paonav::marker::bno055
