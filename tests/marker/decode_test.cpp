// Register-level decoding against known bytes, the axis remap registers and
// the calibration profile formats.
#include <gtest/gtest.h>

#include <cmath>

#include "paonav/marker/bno055/axis_remap.h"
#include "paonav/marker/bno055/calibration_profile.h"
#include "paonav/marker/bno055/registers.h"
#include "paonav/marker/bno055/sample_decoder.h"

namespace paonav::marker::bno055 {
namespace {

TEST(Registers, AddressesAreTheDatasheets) {
  EXPECT_EQ(addr(Reg::kChipId), 0x00);
  EXPECT_EQ(addr(Reg::kPageId), 0x07);
  EXPECT_EQ(addr(Reg::kGyrData), 0x14);
  EXPECT_EQ(addr(Reg::kQuaData), 0x20);
  EXPECT_EQ(addr(Reg::kGrvData), 0x2E);
  EXPECT_EQ(addr(Reg::kTemp), 0x34);
  EXPECT_EQ(addr(Reg::kCalibStat), 0x35);
  EXPECT_EQ(addr(Reg::kSysStatus), 0x39);
  EXPECT_EQ(addr(Reg::kSysErr), 0x3A);
  EXPECT_EQ(addr(Reg::kUnitSel), 0x3B);
  EXPECT_EQ(addr(Reg::kOprMode), 0x3D);
  EXPECT_EQ(addr(Reg::kSysTrigger), 0x3F);
  EXPECT_EQ(addr(Reg::kAxisMapConfig), 0x41);
  EXPECT_EQ(addr(Reg::kAxisMapSign), 0x42);
  EXPECT_EQ(addr(Reg::kAccOffset), 0x55);
  EXPECT_EQ(addr(Reg::kMagRadius) + 1, 0x6A);
  EXPECT_EQ(kDataBlockBytes, 34u);
  EXPECT_EQ(kConfigToModeTime, 7 * kNsPerMs);
  EXPECT_EQ(kModeToConfigTime, 19 * kNsPerMs);
  EXPECT_EQ(kPowerOnResetTime, 650 * kNsPerMs);
}

TEST(Decode, LittleEndianSignedWords) {
  const uint8_t b[] = {0x34, 0x12, 0xFF, 0xFF, 0x00, 0x80, 0xFF, 0x7F};
  EXPECT_EQ(readS16Le(b, 0), 0x1234);
  EXPECT_EQ(readS16Le(b, 2), -1);
  EXPECT_EQ(readS16Le(b, 4), -32768);
  EXPECT_EQ(readS16Le(b, 6), 32767);
  EXPECT_EQ(readU16Le(b, 2), 0xFFFF);
}

TEST(Decode, QuaternionIsScaledBy2To14IncludingNegatives) {
  // w = 0.5 (0x2000), x = -0.5 (0xE000), y = 0.5, z = -0.5.
  const uint8_t b[] = {0x00, 0x20, 0x00, 0xE0, 0x00, 0x20, 0x00, 0xE0};
  const Quat q = decodeQuaternionRaw(b, 0);
  EXPECT_DOUBLE_EQ(q.w(), 0.5);
  EXPECT_DOUBLE_EQ(q.x(), -0.5);
  EXPECT_DOUBLE_EQ(q.y(), 0.5);
  EXPECT_DOUBLE_EQ(q.z(), -0.5);
  const uint8_t one[] = {0x00, 0x40, 0, 0, 0, 0, 0xFF, 0xFF};
  const Quat q1 = decodeQuaternionRaw(one, 0);
  EXPECT_DOUBLE_EQ(q1.w(), 1.0);
  EXPECT_DOUBLE_EQ(q1.z(), -1.0 / 16384.0);
}

TEST(Decode, GyroFollowsUnitSel) {
  // 900 LSB and -900 LSB: +-1 rad/s in rad/s mode; 16 LSB = 1 dps in dps mode.
  const uint8_t rps[] = {0x84, 0x03, 0x7C, 0xFC, 0x00, 0x00};
  const Vec3 w = decodeGyro(rps, 0, kUnitGyrRps);
  EXPECT_DOUBLE_EQ(w.x(), 1.0);
  EXPECT_DOUBLE_EQ(w.y(), -1.0);
  EXPECT_DOUBLE_EQ(w.z(), 0.0);
  const uint8_t dps[] = {0x10, 0x00, 0xF0, 0xFF, 0xA0, 0x05};
  const Vec3 d = decodeGyro(dps, 0, 0);
  EXPECT_NEAR(d.x(), deg2rad(1.0), 1e-12);
  EXPECT_NEAR(d.y(), deg2rad(-1.0), 1e-12);
  EXPECT_NEAR(d.z(), deg2rad(90.0), 1e-12);
}

TEST(Decode, GravityIsHundredthsOfMetresPerSecondSquaredOrMilliG) {
  const uint8_t b[] = {0xD5, 0x03, 0x2B, 0xFC, 0x00, 0x00};  // 981, -981, 0
  const Vec3 g = decodeAcceleration(b, 0, 0);
  EXPECT_DOUBLE_EQ(g.x(), 9.81);
  EXPECT_DOUBLE_EQ(g.y(), -9.81);
  const uint8_t mg[] = {0xE8, 0x03, 0, 0, 0, 0};  // 1000 mg
  EXPECT_NEAR(decodeAcceleration(mg, 0, kUnitAccMg).x(), 9.80665, 1e-9);
}

TEST(Decode, TemperatureIsSignedDegreesOrHalfFahrenheit) {
  EXPECT_DOUBLE_EQ(decodeTemperature(0x1F, 0), 31.0);
  EXPECT_DOUBLE_EQ(decodeTemperature(0xE2, 0), -30.0);
  EXPECT_NEAR(decodeTemperature(25, kUnitTempF), 10.0, 1e-12);  // 1 LSB = 2 degF: 50 degF
}

TEST(Decode, CalibStatFields) {
  const CalibStatus c = CalibStatus::fromByte(0b11100100);
  EXPECT_EQ(c.system, 3);
  EXPECT_EQ(c.gyroscope, 2);
  EXPECT_EQ(c.accelerometer, 1);
  EXPECT_EQ(c.magnetometer, 0);
  EXPECT_EQ(c.toByte(), 0b11100100);
  EXPECT_TRUE(CalibStatus::fromByte(0xFC).full(static_cast<uint8_t>(OprMode::kImu)));
  EXPECT_FALSE(CalibStatus::fromByte(0xFC).full(static_cast<uint8_t>(OprMode::kNdof)));
  EXPECT_TRUE(CalibStatus::fromByte(0xFF).full(static_cast<uint8_t>(OprMode::kNdof)));
}

DataBlock blockFor(const Quat& q, const Vec3& g) {
  DataBlock b{};
  std::span<uint8_t> s(b);
  const size_t qa = addr(Reg::kQuaData) - kDataBlockStart;
  writeS16Le(s, qa, static_cast<int16_t>(std::lround(q.w() * 16384)));
  writeS16Le(s, qa + 2, static_cast<int16_t>(std::lround(q.x() * 16384)));
  writeS16Le(s, qa + 4, static_cast<int16_t>(std::lround(q.y() * 16384)));
  writeS16Le(s, qa + 6, static_cast<int16_t>(std::lround(q.z() * 16384)));
  const size_t ga = addr(Reg::kGrvData) - kDataBlockStart;
  for (int i = 0; i < 3; ++i) writeS16Le(s, ga + 2 * static_cast<size_t>(i), static_cast<int16_t>(std::lround(g[i] * 100)));
  b[addr(Reg::kCalibStat) - kDataBlockStart] = 0xF0;
  return b;
}

TEST(Sanity, AcceptsAConsistentBlock) {
  const Quat q(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()));
  const Vec3 g = q.conjugate() * Vec3(0, 0, 9.81);
  const DecodedData d = decodeData(blockFor(q, g), kUnitGyrRps);
  EXPECT_LT(angleBetween(d.qRI, q), 1e-3);
  EXPECT_EQ(d.calibration.system, 3);
  EXPECT_TRUE(checkSanity(d, {}).ok());
}

TEST(Sanity, RejectsZerosNormErrorsAndDisagreeingGravity) {
  const SanityLimits lim;
  EXPECT_EQ(checkSanity(decodeData(DataBlock{}, 0), lim).error().code, ErrorCode::kCorrupt);
  const Quat q = Quat::Identity();
  DataBlock b = blockFor(q, Vec3(0, 0, 9.81));
  b[addr(Reg::kQuaData) - kDataBlockStart + 1] = 0x60;  // w = 1.5
  EXPECT_FALSE(checkSanity(decodeData(b, 0), lim).ok());
  // Gravity along x while the quaternion says z is up: one of them is corrupt.
  const auto bad = checkSanity(decodeData(blockFor(q, Vec3(9.81, 0, 0)), 0), lim);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("gravity"), std::string::npos);
}

TEST(AxisRemap, DefaultIsIdentityP1) {
  const AxisRemap r;
  EXPECT_EQ(r.configRegister(), 0x24);
  EXPECT_EQ(r.signRegister(), 0x00);
  EXPECT_TRUE(r.matrix().isIdentity());
  EXPECT_EQ(AxisRemap::fromPlacement("P1").value(), r);
}

TEST(AxisRemap, AllDatasheetPlacementsAreRightHanded) {
  for (int i = 0; i < 8; ++i) {
    const auto p = AxisRemap::fromPlacement("P" + std::to_string(i));
    ASSERT_TRUE(p.ok()) << i;
    EXPECT_TRUE(p->rightHanded()) << "P" << i;
  }
}

TEST(AxisRemap, AxesMapToRegisters) {
  // Reported X = chip y, Y = -chip x, Z = chip z: config 0b10'00'01, sign Y.
  const auto r = AxisRemap::fromAxes({"y", "-x", "z"});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->configRegister(), 0x21);
  EXPECT_EQ(r->signRegister(), 0x02);
  EXPECT_EQ(r->matrix() * Vec3(1, 2, 3), Vec3(2, -1, 3));
  EXPECT_EQ(r->describe(), "[y, -x, z]");
}

TEST(AxisRemap, RejectsDuplicatesLeftHandedAndJunk) {
  EXPECT_FALSE(AxisRemap::fromAxes({"x", "x", "z"}).ok());
  EXPECT_FALSE(AxisRemap::fromAxes({"-x", "y", "z"}).ok());  // a mirror
  EXPECT_FALSE(AxisRemap::fromAxes({"x", "y"}).ok());
  EXPECT_FALSE(AxisRemap::fromAxes({"x", "y", "w"}).ok());
  EXPECT_FALSE(AxisRemap::fromRegisters(0x3F, 0).ok());
  EXPECT_FALSE(AxisRemap::fromPlacement("P8").ok());
}

CalibrationProfile sampleProfile() {
  CalibrationProfile p;
  p.accOffset = {-12, 7, -32768};
  p.magOffset = {250, -300, 32767};
  p.gyrOffset = {-1, 0, 2};
  p.accRadius = 1000;
  p.magRadius = 673;
  return p;
}

TEST(CalibrationProfile, RegisterBytesRoundTripLittleEndian) {
  const CalibrationProfile p = sampleProfile();
  const auto b = p.toRegisters();
  EXPECT_EQ(b[0], 0xF4);  // -12 = 0xFFF4, LSB first
  EXPECT_EQ(b[1], 0xFF);
  EXPECT_EQ(b[18], 0xE8);  // acc radius 1000 = 0x03E8 at 0x67
  EXPECT_EQ(b[19], 0x03);
  EXPECT_EQ(CalibrationProfile::fromRegisters(b), p);
}

TEST(CalibrationProfile, TomlRoundTripAndErrorsNameTheKey) {
  const CalibrationProfile p = sampleProfile();
  auto back = CalibrationProfile::fromToml(p.toToml(), "<test>");
  ASSERT_TRUE(back.ok()) << back.error().describe();
  EXPECT_EQ(*back, p);
  auto bad = CalibrationProfile::fromToml("format = \"paonav-bno055-profile-1\"\nacc_offset = [1, 2]\n", "<bad>");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("acc_offset"), std::string::npos);
  EXPECT_FALSE(CalibrationProfile::fromToml("format = \"other\"\n", "<bad>").ok());
  // Not numbers an int16 register can hold (NaN: found by marker_config_fuzz, UB before).
  for (const char* v : {"nan", "inf", "-inf", "1.5", "40000"}) {
    auto r = CalibrationProfile::fromToml(std::string("format = \"paonav-bno055-profile-1\"\nacc_offset = [0, 0, 0]\n"
                                                      "mag_offset = [0, 0, 0]\ngyr_offset = [") +
                                              v + ", 0, 0]\n",
                                          "<bad>");
    ASSERT_FALSE(r.ok()) << v;
    EXPECT_NE(r.error().message.find("gyr_offset: entries must be int16 integers"), std::string::npos)
        << r.error().message;
  }
}

}  // namespace
}  // namespace paonav::marker::bno055
