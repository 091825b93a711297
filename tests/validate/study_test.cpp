#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "paonav/validate/budget.h"
#include "paonav/validate/study.h"

namespace paonav::validate {
namespace {

TEST(Study, DefaultMirrorsThePaper) {
  auto s = defaultStudy();
  ASSERT_TRUE(s.ok()) << s.error().describe();
  EXPECT_EQ(s->cases.size(), 6u);
  EXPECT_EQ(s->reorientations, 20);
  int left = 0;
  for (const auto& c : s->cases) left += c.side == Side::kLeft;
  EXPECT_EQ(left, 3);
  EXPECT_EQ(s->modes.size(), 4u);
  EXPECT_EQ(s->cases[0].name, "P1 L");
}

TEST(Study, CaseScenarioCarriesPlanGeometryAndRegistrationError) {
  auto s = defaultStudy();
  ASSERT_TRUE(s.ok());
  auto sc = scenarioForCase(*s, s->cases[1]);
  ASSERT_TRUE(sc.ok());
  EXPECT_EQ(sc->spec().plan.side, Side::kRight);
  EXPECT_EQ(sc->spec().plan.nativeRadiographic.inclinationDeg, 52.0);
  EXPECT_EQ(sc->phasesOfKind(PhaseKind::kReorientHold).size(), 20u);
  const double regErr = rad2deg(angleOf(sc->spec().qRegistrationError));
  EXPECT_GT(regErr, 0.0);
  EXPECT_LT(regErr, 3.0);
  EXPECT_NEAR(sc->truth(sc->findPhase("attach")->mid()).cameraMarker.t.norm(), 0.15, 0.02);
}

TEST(Study, OcclusionFractionHidesThatShareOfReorientations) {
  auto s = defaultStudy();
  ASSERT_TRUE(s.ok());
  s->noise.occlusionFraction = 0.3;
  auto sc = scenarioForCase(*s, s->cases[0]);
  ASSERT_TRUE(sc.ok());
  int hidden = 0;
  for (const Phase* p : sc->phasesOfKind(PhaseKind::kReorientHold)) hidden += sc->occludedFraction(p->mid()) == 1.0;
  EXPECT_EQ(hidden, 6);
}

TEST(Study, BadStudyNamesTheKey) {
  auto doc = parseToml("modes = [\"mekf\", \"kalman\"]\n[[case]]\nside = \"up\"\n", "s.toml");
  ASSERT_TRUE(doc.ok());
  auto s = parseStudy(*doc);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("modes"), std::string::npos) << s.error().message;
  auto doc2 = parseToml("name = \"x\"\n", "s2.toml");
  auto s2 = parseStudy(*doc2);
  ASSERT_FALSE(s2.ok());
  EXPECT_NE(s2.error().message.find("no [[case]]"), std::string::npos);
}


TEST(Study, ModeSpecsCarryTheirOptionsAndRefuseUnknownOnes) {
  auto m = parseModeSpec("paper:frame,q=0.001,r=0.8");
  ASSERT_TRUE(m.ok()) << m.error().describe();
  EXPECT_EQ(m->kind, "paper");
  EXPECT_EQ(m->label, "paper:frame,q=0.001,r=0.8");
  EXPECT_TRUE(m->readAtFrame);
  EXPECT_DOUBLE_EQ(*m->paperProcessNoisePerS, 0.001);
  EXPECT_DOUBLE_EQ(*m->markerSigmaDeg, 0.8);
  EXPECT_FALSE(m->pelvisImu);
  EXPECT_TRUE(parseModeSpec("mekf:pelvis-imu")->pelvisImu);
  EXPECT_FALSE(parseModeSpec("mekf")->readAtFrame);
  for (const char* bad : {"kalman", "paper:often", "mekf:q=0.1", "paper:q=-1", "paper:r=x", "marker-only:pelvis-imu"}) {
    auto b = parseModeSpec(bad);
    ASSERT_FALSE(b.ok()) << bad;
    EXPECT_NE(b.error().message.find(bad), std::string::npos) << b.error().message;
  }
}

TEST(Study, EveryErrorSourceIsReadFromTheFile) {
  auto doc = parseToml(R"(
modes = ["mekf", "paper:frame"]
[noise]
jpeg_quality = 65
line_time_us = 20
motion_blur = true
intrinsics_focal_rel = 0.004
intrinsics_centre_px = 2.5
intrinsics_distortion = 0.01
print_scale_rel = 0.003
corner_error_mm = 0.05
flatness_mm = 0.2
gyro_scale_error = 0.01
bno055_registers = true
clock_offset_error_ms = 2
wait_before_t0_s = 300
pelvis_motion_deg = 0.5
reference_registration_deg = 0.4
[[case]]
seed = 3
)", "all.toml");
  ASSERT_TRUE(doc.ok());
  auto s = parseStudy(*doc);
  ASSERT_TRUE(s.ok()) << s.error().describe();
  const NoiseModel& n = s->noise;
  EXPECT_EQ(n.jpegQuality, 65);
  EXPECT_TRUE(n.motionBlur && n.bno055Registers);
  EXPECT_DOUBLE_EQ(n.flatnessMm, 0.2);
  EXPECT_DOUBLE_EQ(n.waitBeforeT0S, 300);
  auto sc = scenarioForCase(*s, s->cases[0]);
  ASSERT_TRUE(sc.ok());
  EXPECT_NE(sc->findPhase("wait-before-t0"), nullptr);
  EXPECT_NE(sc->spec().marker.printScale, 1.0);
  EXPECT_NE(sc->spec().imu.gyroScaleError, 0.0);
  EXPECT_EQ(sc->spec().camera.lineTimeUs, 20.0);
  EXPECT_GT(sc->spec().marker.cornerErrorM[2].norm(), 0.0);
  EXPECT_LT(sc->spec().marker.cornerErrorM[2].norm(), 0.002);
  // Host-side draws: deterministic per case, of the configured size.
  const CameraIntrinsics native = sc->spec().camera.intrinsics;
  const CaseErrors e1 = drawCaseErrors(*s, s->cases[0], native), e2 = drawCaseErrors(*s, s->cases[0], native);
  EXPECT_EQ(e1.hostIntrinsics.fx, e2.hostIntrinsics.fx);
  EXPECT_NE(e1.hostIntrinsics.fx, native.fx);
  EXPECT_LT(std::abs(e1.hostIntrinsics.fx / native.fx - 1), 5 * 0.004);
  EXPECT_NE(e1.clockOffsetErrorNs, 0);
  EXPECT_GT(angleOf(e1.qReferenceRegistration), 0.0);
}

// The budget's variants: "none" has no source on, each named variant has
// exactly its own source on, "all" is the study.
TEST(Budget, EachVariantHasOnlyItsOwnSource) {
  auto doc = parseToml(R"(
[noise]
jpeg_quality = 65
gyro_scale_error = 0.01
pelvis_motion_deg = 0.5
wait_before_t0_s = 120
occlusion_fraction = 0.3
occlusion_run = 3
native_axis_error_deg = 1.0
[[case]]
seed = 3
)", "b.toml");
  auto s = parseStudy(*doc);
  ASSERT_TRUE(s.ok());
  const auto variants = budgetVariants(*s);
  ASSERT_GE(variants.size(), 3u);
  EXPECT_EQ(variants.front().name, "none");
  EXPECT_EQ(variants.back().name, "all");
  for (const Variant& v : variants) {
    EXPECT_EQ(v.study.noise.waitBeforeT0S, 120);        // the workflow stays
    EXPECT_EQ(v.study.noise.occlusionFraction, 0.3);
    EXPECT_EQ(v.study.noise.occlusionRun, 3);
    int on = 0;
    for (const BudgetSource& src : budgetSources()) on += src.active(v.study.noise);
    if (v.name == "none") EXPECT_EQ(on, 0);
    else if (v.name != "all") {
      EXPECT_EQ(on, 1) << v.name;
      auto it = std::find_if(budgetSources().begin(), budgetSources().end(),
                             [&](const BudgetSource& b) { return b.name == v.name; });
      ASSERT_NE(it, budgetSources().end());
      EXPECT_TRUE(it->active(v.study.noise)) << v.name;
    }
  }
  // Sources at zero in the study are not run alone (no clock offset here).
  for (const Variant& v : variants) EXPECT_NE(v.name, "clock_offset");
  bool jpeg = false;
  for (const Variant& v : variants) jpeg = jpeg || v.name == "jpeg";
  EXPECT_TRUE(jpeg);
  EXPECT_NE(std::find_if(variants.begin(), variants.end(), [](const Variant& v) { return v.name == "native_axis"; }),
            variants.end());
}

TEST(Budget, WhatIfsAddPelvisImuModesAndChangeTheDesign) {
  auto s = defaultStudy();
  ASSERT_TRUE(s.ok());
  const auto w = whatIfVariants(*s);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_EQ(w[1].name, "pelvis-imu");
  EXPECT_NE(std::find(w[1].study.modes.begin(), w[1].study.modes.end(), "mekf:pelvis-imu"), w[1].study.modes.end());
  EXPECT_EQ(std::find(w[1].study.modes.begin(), w[1].study.modes.end(), "marker-only:pelvis-imu"), w[1].study.modes.end());
  EXPECT_EQ(w[2].study.cases[0].markerSizeM, 0.05);
  EXPECT_EQ(w[3].fps, 120.0);
}

}  // namespace
}  // namespace paonav::validate
