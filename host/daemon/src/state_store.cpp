#include "paonav/daemon/state_store.h"

#include <cmath>
#include <system_error>

#include "paonav/common/atomic_file.h"
#include "paonav/common/proto_util.h"

namespace paonav::daemon {
namespace {

constexpr uint32_t kFormat = 1;

bool unitQuat(const v1::Quaternion& q) { return fromProto(q).ok(); }

std::string validate(const v1::CalibrationRecord& r) {
  if (r.format() != kFormat) return "unknown format " + std::to_string(r.format());
  if (!r.has_result() || !unitQuat(r.result().q_a_i())) return "q_a_i missing or not a unit quaternion";
  return {};
}
std::string validate(const v1::RegistrationRecord& r) {
  if (r.format() != kFormat) return "unknown format " + std::to_string(r.format());
  if (!r.has_result() || !unitQuat(r.result().q_r_p())) return "q_r_p missing or not a unit quaternion";
  return {};
}
std::string validate(const v1::TrackingReferenceRecord& r) {
  if (r.format() != kFormat) return "unknown format " + std::to_string(r.format());
  if (!unitQuat(r.q_c_p()) || !unitQuat(r.q_a_p()) || !unitQuat(r.q_c_a_t0()))
    return "a reference quaternion is missing or not unit";
  if (r.side() != v1::HIP_SIDE_LEFT && r.side() != v1::HIP_SIDE_RIGHT) return "hip side missing";
  if (!std::isfinite(r.native_inclination_deg()) || !std::isfinite(r.native_anteversion_deg()))
    return "native angles not finite";
  return {};
}

template <typename T>
Loaded<T> load(const std::filesystem::path& path) {
  Loaded<T> out;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return out;
  auto text = readFile(path, 1 << 20);
  if (!text.ok()) {
    out.problem = path.string() + ": " + text.error().describe();
    return out;
  }
  T record;
  if (auto st = fromJson(*text, &record); !st.ok()) {
    out.problem = path.string() + ": corrupt, ignored (" + st.error().message + ")";
    return out;
  }
  if (auto why = validate(record); !why.empty()) {
    out.problem = path.string() + ": invalid, ignored (" + why + ")";
    return out;
  }
  out.record = std::move(record);
  return out;
}

template <typename T>
Status save(const std::filesystem::path& path, T record) {
  record.set_format(kFormat);
  PAONAV_ASSIGN_OR_RETURN(std::string json, toJson(record, true));
  return writeFileAtomic(path, json + "\n");
}

Status removeFile(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (ec) return Error(ErrorCode::kIo, "cannot remove " + path.string() + ": " + ec.message(), ec.value());
  return okStatus();
}

}  // namespace

Status StateStore::prepare() const {
  std::error_code ec;
  std::filesystem::create_directories(dir_ / "calibration", ec);
  if (ec) return Error(ErrorCode::kIo, "cannot create state directory " + dir_.string() + ": " + ec.message(), ec.value());
  return okStatus();
}

std::filesystem::path StateStore::calibrationPath(const std::string& markerId) const {
  return dir_ / "calibration" / ("marker-" + markerId + ".json");
}

Loaded<v1::CalibrationRecord> StateStore::loadCalibration(const std::string& markerId) const {
  auto l = load<v1::CalibrationRecord>(calibrationPath(markerId));
  if (l.record && l.record->result().marker_id() != markerId) {
    l.problem = calibrationPath(markerId).string() + ": belongs to marker " + l.record->result().marker_id() + ", ignored";
    l.record.reset();
  }
  return l;
}
Loaded<v1::RegistrationRecord> StateStore::loadRegistration() const { return load<v1::RegistrationRecord>(registrationPath()); }
Loaded<v1::TrackingReferenceRecord> StateStore::loadTracking() const { return load<v1::TrackingReferenceRecord>(trackingPath()); }

Status StateStore::saveCalibration(const v1::CalibrationRecord& r) const {
  return save(calibrationPath(r.result().marker_id()), r);
}
Status StateStore::saveRegistration(const v1::RegistrationRecord& r) const { return save(registrationPath(), r); }
Status StateStore::saveTracking(const v1::TrackingReferenceRecord& r) const { return save(trackingPath(), r); }

Status StateStore::removeCalibration(const std::string& markerId) const { return removeFile(calibrationPath(markerId)); }
Status StateStore::removeRegistration() const { return removeFile(registrationPath()); }
Status StateStore::removeTracking() const { return removeFile(trackingPath()); }

}  // namespace paonav::daemon
