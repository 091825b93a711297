#include "paonav/common/acetabular.h"

#include <cmath>

namespace paonav {

const char* sideName(Side side) { return side == Side::kLeft ? "left" : "right"; }

Result<Side> parseSide(std::string_view text) {
  if (text == "left" || text == "l" || text == "L") return Side::kLeft;
  if (text == "right" || text == "r" || text == "R") return Side::kRight;
  return Error(ErrorCode::kInvalidArgument, "hip side \"" + std::string(text) + "\" is not left or right");
}

Vec3 axisFromRadiographic(Side side, const AnglePair& r) {
  const double ri = deg2rad(r.inclinationDeg);
  const double ra = deg2rad(r.anteversionDeg);
  const double l = std::cos(ra) * std::sin(ri);
  const double d = std::cos(ra) * std::cos(ri);
  const double a = std::sin(ra);
  return Vec3(side == Side::kRight ? -l : l, -d, a);
}

Result<AcetabularOrientation> orientationFromAxis(Side side, const Vec3& nIn) {
  const double norm = nIn.norm();
  if (!nIn.allFinite() || norm < 1e-9)
    return Error(ErrorCode::kInvalidArgument, "acetabular axis is zero or not finite");
  const Vec3 n = nIn / norm;
  const double l = side == Side::kRight ? -n.x() : n.x();
  const double a = n.z();
  const double d = -n.y();
  AcetabularOrientation o;
  o.radiographic = {rad2deg(std::atan2(l, d)), rad2deg(std::asin(std::clamp(a, -1.0, 1.0)))};
  o.operative = {rad2deg(std::asin(std::clamp(l, -1.0, 1.0))), rad2deg(std::atan2(a, d))};
  o.anatomic = {rad2deg(std::acos(std::clamp(d, -1.0, 1.0))), rad2deg(std::atan2(a, l))};
  return o;
}

AnglePair radiographicToOperative(const AnglePair& r) {
  return orientationFromAxis(Side::kRight, axisFromRadiographic(Side::kRight, r)).value().operative;
}

AnglePair radiographicToAnatomic(const AnglePair& r) {
  return orientationFromAxis(Side::kRight, axisFromRadiographic(Side::kRight, r)).value().anatomic;
}

}  // namespace paonav
