#include <gtest/gtest.h>

#include "paonav/common/config.h"

namespace paonav {
namespace {

TEST(Config, ReadsValuesAndDefaults) {
  auto doc = parseToml("[imu]\nrate_hz = 50\nname = \"x\"\n[a.b]\nc = [1, 2.5, 3]\n", "t.toml");
  ASSERT_TRUE(doc.ok());
  ConfigReader r(*doc);
  EXPECT_EQ(r.number("imu.rate_hz", 100.0), 50.0);
  EXPECT_EQ(r.string("imu.name", "y"), "x");
  EXPECT_EQ(r.number("imu.missing", 7.0), 7.0);
  EXPECT_EQ(r.numbers("a.b.c", {}, 3), (std::vector<double>{1, 2.5, 3}));
  EXPECT_TRUE(r.finish().ok());
}

TEST(Config, SyntaxErrorNamesFileAndLine) {
  auto doc = parseToml("a = 1\nb = = 2\n", "bad.toml");
  ASSERT_FALSE(doc.ok());
  EXPECT_NE(doc.error().message.find("bad.toml:2"), std::string::npos) << doc.error().message;
}

TEST(Config, WrongTypeNamesFileAndKey) {
  auto doc = parseToml("[imu]\nrate_hz = \"fast\"\n", "m.toml");
  ConfigReader r(*doc);
  EXPECT_EQ(r.number("imu.rate_hz", 100.0), 100.0);
  auto st = r.finish();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("m.toml: imu.rate_hz: expected a number"), std::string::npos)
      << st.error().message;
}

TEST(Config, OutOfRangeIsAnError) {
  auto doc = parseToml("rate = 5000\n", "m.toml");
  ConfigReader r(*doc);
  r.number("rate", 1, {1, 100});
  auto st = r.finish();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("rate: 5000 is outside [1, 100]"), std::string::npos) << st.error().message;
}

TEST(Config, UnknownKeysAreReportedWithTheirPath) {
  auto doc = parseToml("[imu]\nrate_hz = 50\nrat_hz = 40\n[[phase]]\nname = \"a\"\ntypo = 1\n", "m.toml");
  ConfigReader r(*doc);
  r.number("imu.rate_hz", 100);
  for (auto& p : r.tables("phase")) p.string("name", "");
  auto st = r.finish();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("imu.rat_hz"), std::string::npos) << st.error().message;
  EXPECT_NE(st.error().message.find("phase[0].typo"), std::string::npos) << st.error().message;
}

TEST(Config, AllowedStringsAreEnforced) {
  auto doc = parseToml("mode = \"fast\"\n", "m.toml");
  ConfigReader r(*doc);
  EXPECT_EQ(r.string("mode", "mekf", {"mekf", "paper"}), "mekf");
  auto st = r.finish();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("\"fast\" is not one of: mekf, paper"), std::string::npos);
}

TEST(Config, MissingFileIsNotFound) {
  auto doc = loadToml("/nonexistent/paonav.toml");
  ASSERT_FALSE(doc.ok());
  EXPECT_EQ(doc.error().code, ErrorCode::kNotFound);
  EXPECT_NE(doc.error().message.find("/nonexistent/paonav.toml"), std::string::npos);
}

}  // namespace
}  // namespace paonav
