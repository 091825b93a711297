#pragma once
// BNO055 axis remap (AXIS_MAP_CONFIG 0x41 / AXIS_MAP_SIGN 0x42, datasheet
// section 3.4): which physical sensor axis, with which sign, the chip reports
// as its X, Y and Z. As a matrix M (signed permutation): v_out = M * v_chip.
//
// Config form: three signed axis names, the source of the reported X, Y and
// Z: ["x","y","z"] is the reset default (placement P1), ["y","-x","z"] reports
// the chip's y as X and its -x as Y. The datasheet placements P0..P7 are
// accepted by name. Only right-handed remaps are accepted: a left-handed one
// turns the fused quaternion into a reflection, which no rotation can express.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "paonav/common/result.h"
#include "paonav/common/rotation.h"

namespace paonav::marker::bno055 {

class AxisRemap {
 public:
  // The reset default: identity (P1).
  AxisRemap() = default;
  // From the two register values. Fails (kInvalidArgument) when an axis is
  // used twice or the code 3 appears (the datasheet calls that invalid).
  static Result<AxisRemap> fromRegisters(uint8_t config, uint8_t sign);
  // From three signed axis names ("x", "-y", ...), reported X, Y, Z.
  static Result<AxisRemap> fromAxes(const std::vector<std::string>& axes);
  // From a datasheet placement name "P0".."P7".
  static Result<AxisRemap> fromPlacement(const std::string& name);

  uint8_t configRegister() const { return config_; }
  uint8_t signRegister() const { return sign_; }
  // M: v_out = M * v_chip. Entries are 0 or +-1.
  Mat3 matrix() const;
  bool rightHanded() const { return matrix().determinant() > 0; }
  // "[x, y, z]" style, for logs.
  std::string describe() const;
  bool operator==(const AxisRemap&) const = default;

 private:
  AxisRemap(uint8_t config, uint8_t sign) : config_(config), sign_(sign) {}
  uint8_t config_ = 0x24;
  uint8_t sign_ = 0x00;
};

}  // namespace paonav::marker::bno055
