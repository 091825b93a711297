#include <gtest/gtest.h>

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

}  // namespace
}  // namespace paonav::validate
