#pragma once
// Acetabular orientation after Murray (1993), "The definition and measurement
// of acetabular orientation". The acetabular axis n points out of the
// acetabulum and is expressed in the anterior pelvic plane frame P (DESIGN
// §2: x right->left ASIS, y superior, z anterior). Per side:
//   lateral l = -n_x (right hip) or +n_x (left), anterior a = n_z, distal d = -n_y.
//   radiographic RI = atan2(l, d), RA = asin(a)
//   operative    OI = asin(l),     OA = atan2(a, d)
//   anatomic     AI = acos(d),     AA = atan2(a, l)
// It lives in common because the scenario's ground truth needs it as much as
// the host does.

#include "paonav/common/result.h"
#include "paonav/common/rotation.h"

namespace paonav {

enum class Side { kLeft, kRight };

const char* sideName(Side side);
Result<Side> parseSide(std::string_view text);  // "left" | "right" (also "l" | "r")

struct AnglePair {
  double inclinationDeg = 0.0;
  double anteversionDeg = 0.0;
};

struct AcetabularOrientation {
  AnglePair radiographic;
  AnglePair operative;
  AnglePair anatomic;
};

// Axis n in P from radiographic angles (degrees).
Vec3 axisFromRadiographic(Side side, const AnglePair& radiographic);
// All three definitions from an axis in P (normalised internally).
Result<AcetabularOrientation> orientationFromAxis(Side side, const Vec3& nP);
// Conversions between the definitions, degrees.
AnglePair radiographicToOperative(const AnglePair& r);
AnglePair radiographicToAnatomic(const AnglePair& r);

}  // namespace paonav
