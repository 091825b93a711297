#include "paonav/marker/i2c/linux_i2c_bus.h"

#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>
#include <vector>

namespace paonav::marker::i2c {
namespace {

std::string hex(unsigned v) {
  std::ostringstream os;
  os << "0x" << std::hex << v;
  return os.str();
}

// A transfer is at most a register address plus the BNO055's largest burst.
constexpr size_t kMaxTransfer = 128;

}  // namespace

Error i2cErrnoError(int err, const std::string& what) {
  ErrorCode code = ErrorCode::kIo;
  std::string hint;
  switch (err) {
    case ENXIO:      // no ACK on the address (most adapters)
    case EREMOTEIO:  // NACK on address or data (i2c-bcm2835, designware, ...)
      code = ErrorCode::kUnavailable;
      hint = " (device did not acknowledge)";
      break;
    case ETIMEDOUT:
      code = ErrorCode::kTimeout;
      hint = " (bus timeout: SCL held low?)";
      break;
    case EAGAIN:     // arbitration lost / bus busy
    case EBUSY:
      code = ErrorCode::kUnavailable;
      hint = " (bus busy or arbitration lost)";
      break;
    case ENOENT:
    case ENODEV:
      code = ErrorCode::kNotFound;
      hint = " (is I2C enabled? Raspberry Pi: dtparam=i2c_arm=on in config.txt)";
      break;
    case EACCES:
    case EPERM:
      code = ErrorCode::kPrecondition;
      hint = " (add the service user to group i2c)";
      break;
    case EOPNOTSUPP:
    case ENOTTY:
      code = ErrorCode::kUnsupported;
      hint = " (not an I2C adapter, or the adapter cannot do this transfer)";
      break;
    case EINVAL:
      code = ErrorCode::kInvalidArgument;
      break;
    default:
      break;
  }
  return Error(code, what + ": " + std::strerror(err) + hint, err);
}

Result<std::unique_ptr<LinuxI2cBus>> LinuxI2cBus::open(const std::string& path, const LinuxI2cOptions& options) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return i2cErrnoError(errno, "opening " + path);
  // RAII from here: the object owns fd even if a check below fails.
  std::unique_ptr<LinuxI2cBus> bus(new LinuxI2cBus(fd, path));
  unsigned long funcs = 0;
  if (::ioctl(fd, I2C_FUNCS, &funcs) < 0) return i2cErrnoError(errno, "I2C_FUNCS on " + path);
  if ((funcs & I2C_FUNC_I2C) == 0)
    return Error(ErrorCode::kUnsupported,
                 path + " is an SMBus-only adapter; the BNO055 needs plain I2C (I2C_RDWR with repeated start)");
  // I2C_TIMEOUT is in units of 10 ms.
  const unsigned long ticks = static_cast<unsigned long>((std::max(options.timeoutMs, 10) + 9) / 10);
  if (::ioctl(fd, I2C_TIMEOUT, ticks) < 0) return i2cErrnoError(errno, "I2C_TIMEOUT on " + path);
  if (::ioctl(fd, I2C_RETRIES, static_cast<unsigned long>(std::max(options.retries, 0))) < 0)
    return i2cErrnoError(errno, "I2C_RETRIES on " + path);
  return bus;
}

LinuxI2cBus::~LinuxI2cBus() {
  if (fd_ >= 0) ::close(fd_);
}

Status LinuxI2cBus::writeRegisters(uint8_t address, uint8_t reg, std::span<const uint8_t> data) {
  if (data.size() + 1 > kMaxTransfer)
    return Error(ErrorCode::kInvalidArgument, "I2C write of " + std::to_string(data.size()) + " bytes is too long");
  uint8_t buf[kMaxTransfer];
  buf[0] = reg;
  std::memcpy(buf + 1, data.data(), data.size());
  i2c_msg msg{};
  msg.addr = address;
  msg.flags = 0;
  msg.len = static_cast<uint16_t>(data.size() + 1);
  msg.buf = buf;
  i2c_rdwr_ioctl_data xfer{&msg, 1};
  if (::ioctl(fd_, I2C_RDWR, &xfer) < 0)
    return i2cErrnoError(errno, "writing " + hex(address) + " reg " + hex(reg) + " on " + path_);
  return okStatus();
}

Status LinuxI2cBus::readRegisters(uint8_t address, uint8_t reg, std::span<uint8_t> out) {
  if (out.empty() || out.size() > kMaxTransfer)
    return Error(ErrorCode::kInvalidArgument, "I2C read of " + std::to_string(out.size()) + " bytes");
  uint8_t regBuf = reg;
  i2c_msg msgs[2]{};
  msgs[0].addr = address;
  msgs[0].flags = 0;
  msgs[0].len = 1;
  msgs[0].buf = &regBuf;
  msgs[1].addr = address;
  msgs[1].flags = I2C_M_RD;  // repeated start, no STOP in between
  msgs[1].len = static_cast<uint16_t>(out.size());
  msgs[1].buf = out.data();
  i2c_rdwr_ioctl_data xfer{msgs, 2};
  if (::ioctl(fd_, I2C_RDWR, &xfer) < 0)
    return i2cErrnoError(errno, "reading " + hex(address) + " reg " + hex(reg) + " on " + path_);
  return okStatus();
}

}  // namespace paonav::marker::i2c
