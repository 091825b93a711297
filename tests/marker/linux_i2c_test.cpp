// Linux i2c-dev: without hardware only the open/ioctl error paths can run,
// and the errno mapping that every transfer error goes through.
#include <gtest/gtest.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "paonav/marker/i2c/linux_i2c_bus.h"

namespace paonav::marker::i2c {
namespace {

TEST(LinuxI2cBus, MissingAdapterNamesThePath) {
  auto bus = LinuxI2cBus::open("/dev/i2c-99");
  ASSERT_FALSE(bus.ok());
  EXPECT_EQ(bus.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(bus.error().sysErrno, ENOENT);
  EXPECT_NE(bus.error().message.find("/dev/i2c-99"), std::string::npos);
  EXPECT_NE(bus.error().message.find("i2c_arm"), std::string::npos) << "hints at enabling I2C";
}

TEST(LinuxI2cBus, ADeviceThatIsNotAnAdapterIsRefusedAtTheFuncsCheck) {
  auto bus = LinuxI2cBus::open("/dev/null");
  ASSERT_FALSE(bus.ok());
  EXPECT_EQ(bus.error().code, ErrorCode::kUnsupported);
  EXPECT_NE(bus.error().message.find("I2C_FUNCS on /dev/null"), std::string::npos) << bus.error().message;
}

TEST(LinuxI2cBus, ARegularFileIsRefusedToo) {
  const auto path = std::filesystem::temp_directory_path() / ("paonav-not-i2c-" + std::to_string(::getpid()));
  std::ofstream(path) << "x";
  auto bus = LinuxI2cBus::open(path.string());
  ASSERT_FALSE(bus.ok());
  EXPECT_NE(bus.error().message.find(path.string()), std::string::npos);
  std::filesystem::remove(path);
}

struct ErrnoCase {
  int err;
  ErrorCode code;
};

class I2cErrnoMapping : public ::testing::TestWithParam<ErrnoCase> {};

TEST_P(I2cErrnoMapping, MapsToTheSeamsErrorCodes) {
  const Error e = i2cErrnoError(GetParam().err, "reading 0x28 reg 0x20 on /dev/i2c-1");
  EXPECT_EQ(e.code, GetParam().code) << e.message;
  EXPECT_EQ(e.sysErrno, GetParam().err);
  EXPECT_EQ(e.message.rfind("reading 0x28 reg 0x20 on /dev/i2c-1: ", 0), 0u);
}

INSTANTIATE_TEST_SUITE_P(Errnos, I2cErrnoMapping,
                         ::testing::Values(ErrnoCase{ENXIO, ErrorCode::kUnavailable},
                                           ErrnoCase{EREMOTEIO, ErrorCode::kUnavailable},
                                           ErrnoCase{EAGAIN, ErrorCode::kUnavailable},
                                           ErrnoCase{ETIMEDOUT, ErrorCode::kTimeout},
                                           ErrnoCase{EIO, ErrorCode::kIo},
                                           ErrnoCase{ENOENT, ErrorCode::kNotFound},
                                           ErrnoCase{EACCES, ErrorCode::kPrecondition},
                                           ErrnoCase{EOPNOTSUPP, ErrorCode::kUnsupported},
                                           ErrnoCase{EINVAL, ErrorCode::kInvalidArgument}));

}  // namespace
}  // namespace paonav::marker::i2c
