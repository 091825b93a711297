#include "paonav/marker/bno055/axis_remap.h"

#include <array>

namespace paonav::marker::bno055 {
namespace {

// Datasheet table 3-7: AXIS_MAP_CONFIG / AXIS_MAP_SIGN for placements P0..P7.
constexpr std::array<std::array<uint8_t, 2>, 8> kPlacements = {{
    {0x21, 0x04}, {0x24, 0x00}, {0x24, 0x06}, {0x21, 0x02},
    {0x24, 0x03}, {0x21, 0x01}, {0x21, 0x07}, {0x24, 0x05},
}};

// Sign bit of reported axis i (0 = X): X is bit 2, Y bit 1, Z bit 0.
constexpr uint8_t signBit(int i) { return static_cast<uint8_t>(1u << (2 - i)); }

}  // namespace

Result<AxisRemap> AxisRemap::fromRegisters(uint8_t config, uint8_t sign) {
  if ((config & 0xC0) != 0 || (sign & 0xF8) != 0)
    return Error(ErrorCode::kInvalidArgument, "axis remap registers have reserved bits set");
  bool used[3] = {false, false, false};
  for (int i = 0; i < 3; ++i) {
    const int src = (config >> (2 * i)) & 3;
    if (src == 3 || used[src])
      return Error(ErrorCode::kInvalidArgument,
                   "AXIS_MAP_CONFIG 0x" + std::to_string(config) + " maps an axis twice or uses code 3");
    used[src] = true;
  }
  return AxisRemap(config, sign);
}

Result<AxisRemap> AxisRemap::fromAxes(const std::vector<std::string>& axes) {
  if (axes.size() != 3)
    return Error(ErrorCode::kInvalidArgument, "axis remap needs three entries (sources of X, Y, Z)");
  uint8_t config = 0;
  uint8_t sign = 0;
  for (int i = 0; i < 3; ++i) {
    std::string a = axes[static_cast<size_t>(i)];
    bool negative = false;
    if (!a.empty() && (a[0] == '-' || a[0] == '+')) {
      negative = a[0] == '-';
      a = a.substr(1);
    }
    int src = -1;
    if (a == "x" || a == "X") src = 0;
    if (a == "y" || a == "Y") src = 1;
    if (a == "z" || a == "Z") src = 2;
    if (src < 0)
      return Error(ErrorCode::kInvalidArgument,
                   "axis remap entry \"" + axes[static_cast<size_t>(i)] + "\" is not x, y or z with an optional sign");
    config = static_cast<uint8_t>(config | src << (2 * i));
    if (negative) sign = static_cast<uint8_t>(sign | signBit(i));
  }
  PAONAV_ASSIGN_OR_RETURN(AxisRemap r, fromRegisters(config, sign));
  if (!r.rightHanded())
    return Error(ErrorCode::kInvalidArgument,
                 "axis remap " + r.describe() + " is left-handed (a mirror image); flip one sign");
  return r;
}

Result<AxisRemap> AxisRemap::fromPlacement(const std::string& name) {
  if (name.size() == 2 && (name[0] == 'P' || name[0] == 'p') && name[1] >= '0' && name[1] <= '7') {
    const auto& p = kPlacements[static_cast<size_t>(name[1] - '0')];
    return fromRegisters(p[0], p[1]);
  }
  return Error(ErrorCode::kInvalidArgument, "placement \"" + name + "\" is not one of P0..P7");
}

Mat3 AxisRemap::matrix() const {
  Mat3 m = Mat3::Zero();
  for (int i = 0; i < 3; ++i) {
    const int src = (config_ >> (2 * i)) & 3;
    m(i, src) = (sign_ & signBit(i)) ? -1.0 : 1.0;
  }
  return m;
}

std::string AxisRemap::describe() const {
  static const char* names[] = {"x", "y", "z", "?"};
  std::string out = "[";
  for (int i = 0; i < 3; ++i) {
    if (i) out += ", ";
    if (sign_ & signBit(i)) out += "-";
    out += names[(config_ >> (2 * i)) & 3];
  }
  return out + "]";
}

}  // namespace paonav::marker::bno055
