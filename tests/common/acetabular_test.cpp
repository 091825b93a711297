#include <gtest/gtest.h>

#include "paonav/common/acetabular.h"

namespace paonav {
namespace {

// DESIGN §3 check values (Murray 1993): RI 40 / RA 15.
TEST(Acetabular, MurrayCheckValues) {
  const AnglePair r{40.0, 15.0};
  const AnglePair op = radiographicToOperative(r);
  const AnglePair an = radiographicToAnatomic(r);
  EXPECT_NEAR(op.inclinationDeg, 38.38, 0.005);
  EXPECT_NEAR(op.anteversionDeg, 19.28, 0.005);
  EXPECT_NEAR(an.inclinationDeg, 42.27, 0.005);
  EXPECT_NEAR(an.anteversionDeg, 22.63, 0.005);
}

struct AngleCase {
  double ri, ra;
};
class AcetabularRoundTrip : public ::testing::TestWithParam<AngleCase> {};

TEST_P(AcetabularRoundTrip, RadiographicSurvivesAxisRoundTripOnBothSides) {
  for (Side side : {Side::kLeft, Side::kRight}) {
    const AngleCase c = GetParam();
    const Vec3 n = axisFromRadiographic(side, {c.ri, c.ra});
    EXPECT_NEAR(n.norm(), 1.0, 1e-12);
    auto o = orientationFromAxis(side, n);
    ASSERT_TRUE(o.ok());
    EXPECT_NEAR(o->radiographic.inclinationDeg, c.ri, 1e-9);
    EXPECT_NEAR(o->radiographic.anteversionDeg, c.ra, 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Angles, AcetabularRoundTrip,
                         ::testing::Values(AngleCase{40, 15}, AngleCase{52, 12}, AngleCase{35, 25},
                                           AngleCase{60, -5}, AngleCase{10, 40}, AngleCase{45, 0}));

TEST(Acetabular, SidesMirrorAcrossTheSagittalPlane) {
  const Vec3 r = axisFromRadiographic(Side::kRight, {45, 20});
  const Vec3 l = axisFromRadiographic(Side::kLeft, {45, 20});
  EXPECT_NEAR(r.x(), -l.x(), 1e-12);
  EXPECT_LT(r.x(), 0.0);  // right hip: lateral is -x (x points right -> left)
  EXPECT_NEAR(r.y(), l.y(), 1e-12);
  EXPECT_LT(r.y(), 0.0);  // distal is -y
  EXPECT_GT(r.z(), 0.0);  // anteverted: anterior
}

TEST(Acetabular, RejectsZeroAxisAndBadSide) {
  EXPECT_FALSE(orientationFromAxis(Side::kLeft, Vec3::Zero()).ok());
  EXPECT_FALSE(parseSide("up").ok());
  EXPECT_EQ(parseSide("left").value(), Side::kLeft);
}

}  // namespace
}  // namespace paonav
