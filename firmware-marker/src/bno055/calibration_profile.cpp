#include "paonav/marker/bno055/calibration_profile.h"

#include <sstream>
#include <system_error>

#include "paonav/common/atomic_file.h"
#include "paonav/common/config.h"

namespace paonav::marker::bno055 {
namespace {

constexpr const char* kFormat = "paonav-bno055-profile-1";

std::string triple(const std::array<int16_t, 3>& v) {
  std::ostringstream os;
  os << "[" << v[0] << ", " << v[1] << ", " << v[2] << "]";
  return os.str();
}

}  // namespace

std::array<uint8_t, kProfileBytes> CalibrationProfile::toRegisters() const {
  std::array<uint8_t, kProfileBytes> b{};
  std::span<uint8_t> s(b);
  for (size_t i = 0; i < 3; ++i) {
    writeS16Le(s, 0 + 2 * i, accOffset[i]);
    writeS16Le(s, 6 + 2 * i, magOffset[i]);
    writeS16Le(s, 12 + 2 * i, gyrOffset[i]);
  }
  writeS16Le(s, 18, accRadius);
  writeS16Le(s, 20, magRadius);
  return b;
}

CalibrationProfile CalibrationProfile::fromRegisters(std::span<const uint8_t> b) {
  CalibrationProfile p;
  for (size_t i = 0; i < 3; ++i) {
    p.accOffset[i] = readS16Le(b, 0 + 2 * i);
    p.magOffset[i] = readS16Le(b, 6 + 2 * i);
    p.gyrOffset[i] = readS16Le(b, 12 + 2 * i);
  }
  p.accRadius = readS16Le(b, 18);
  p.magRadius = readS16Le(b, 20);
  return p;
}

std::string CalibrationProfile::toToml() const {
  std::ostringstream os;
  os << "# BNO055 calibration profile (registers 0x55-0x6A), written by paonav-marker.\n"
     << "# Restored at every start and after every reset of the chip. Delete to recalibrate.\n"
     << "format = \"" << kFormat << "\"\n"
     << "acc_offset = " << triple(accOffset) << "\n"
     << "mag_offset = " << triple(magOffset) << "\n"
     << "gyr_offset = " << triple(gyrOffset) << "\n"
     << "acc_radius = " << accRadius << "\n"
     << "mag_radius = " << magRadius << "\n";
  return os.str();
}

Result<CalibrationProfile> CalibrationProfile::fromToml(std::string_view text, const std::string& source) {
  PAONAV_ASSIGN_OR_RETURN(TomlDocument doc, parseToml(text, source));
  ConfigReader r(doc);
  const std::string format = r.string("format", "");
  if (format != kFormat) r.fail("format", "expected \"" + std::string(kFormat) + "\"");
  CalibrationProfile p;
  const Range s16{-32768, 32767};
  auto readTriple = [&](const char* key, std::array<int16_t, 3>* out) {
    const auto v = r.numbers(key, {}, 3);
    if (v.size() != 3) {
      r.fail(key, "needs three integers");
      return;
    }
    for (size_t i = 0; i < 3; ++i) {
      // In range first (NaN is not): only then is the integer cast defined.
      if (!(v[i] >= s16.lo && v[i] <= s16.hi) || v[i] != static_cast<double>(static_cast<int64_t>(v[i])))
        r.fail(key, "entries must be int16 integers");
      else
        (*out)[i] = static_cast<int16_t>(v[i]);
    }
  };
  readTriple("acc_offset", &p.accOffset);
  readTriple("mag_offset", &p.magOffset);
  readTriple("gyr_offset", &p.gyrOffset);
  p.accRadius = static_cast<int16_t>(r.integer("acc_radius", 0, s16));
  p.magRadius = static_cast<int16_t>(r.integer("mag_radius", 0, s16));
  PAONAV_TRY(r.finish());
  return p;
}

Status saveProfile(const std::filesystem::path& path, const CalibrationProfile& profile) {
  auto st = writeFileAtomic(path, profile.toToml());
  if (!st) return st.error().wrap("saving BNO055 calibration profile " + path.string());
  return okStatus();
}

Result<CalibrationProfile> loadProfile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return Error(ErrorCode::kNotFound, "no BNO055 calibration profile at " + path.string());
  PAONAV_ASSIGN_OR_RETURN(std::string text, readFile(path, 64 << 10));
  return CalibrationProfile::fromToml(text, path.string());
}

}  // namespace paonav::marker::bno055
