#include "paonav/daemon/state_store.h"

#include <fcntl.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <system_error>

#include "paonav/common/atomic_file.h"
#include "paonav/common/clock.h"
#include "paonav/common/proto_util.h"

namespace paonav::daemon {
namespace {

// The record content's format (the host core's TrackingReference reads the
// same number). The integrity tag and the digests are additive fields; a
// file without a tag (as written before them) is refused as unsigned.
constexpr uint32_t kFormat = 1;
// 2020-01-01: a record dated earlier comes from a host clock that was never
// set, or from an edit ("1970").
constexpr int64_t kEarliestUnixS = 1577836800;
constexpr size_t kMaxStateFileBytes = 1 << 20;

std::string hex(const unsigned char* p, size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  s.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    s.push_back(d[p[i] >> 4]);
    s.push_back(d[p[i] & 15]);
  }
  return s;
}

// The bytes the tag and the digest cover: the record's type name, a NUL and
// its deterministic serialization with `integrity` cleared, so a record of
// one type can never pass as another.
template <typename M>
std::string signedBytes(const M& record) {
  M copy = record;
  copy.clear_integrity();
  copy.set_format(kFormat);  // the in-memory record and the saved one digest the same
  std::string out = copy.GetDescriptor()->full_name();
  out.push_back('\0');
  std::string body;
  google::protobuf::io::StringOutputStream sos(&body);
  {
    google::protobuf::io::CodedOutputStream cos(&sos);
    cos.SetSerializationDeterministic(true);
    copy.SerializeToCodedStream(&cos);
  }
  return out + body;
}

std::string signedBytesOf(const google::protobuf::Message& m) {
  if (auto* c = dynamic_cast<const v1::CalibrationRecord*>(&m)) return signedBytes(*c);
  if (auto* r = dynamic_cast<const v1::RegistrationRecord*>(&m)) return signedBytes(*r);
  if (auto* t = dynamic_cast<const v1::TrackingReferenceRecord*>(&m)) return signedBytes(*t);
  return m.GetDescriptor()->full_name() + '\0' + m.SerializeAsString();
}

bool unitQuat(const v1::Quaternion& q) {
  return std::isfinite(q.w()) && std::isfinite(q.x()) && std::isfinite(q.y()) && std::isfinite(q.z()) && fromProto(q).ok();
}

std::string readBootId() {
  auto text = readFile("/proc/sys/kernel/random/boot_id", 256);
  if (!text.ok()) return {};
  std::string s = *text;
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string checkCalibration(const v1::CalibrationRecord& r, const std::string& markerId) {
  if (!r.has_result() || !unitQuat(r.result().q_a_i())) return "q_a_i missing or not a finite unit quaternion";
  if (r.result().marker_id() != markerId) return "belongs to marker " + r.result().marker_id() + ", not " + markerId;
  if (!std::isfinite(r.result().residual_deg()) || r.result().residual_deg() < 0) return "residual not a finite non-negative number";
  return {};
}
std::string checkRegistration(const v1::RegistrationRecord& r, const std::string& markerId) {
  if (!r.has_result() || !unitQuat(r.result().q_r_p())) return "q_r_p missing or not a finite unit quaternion";
  if (r.marker_id() != markerId) return "made with marker " + r.marker_id() + ", not " + markerId;
  if (r.calibration_digest().empty()) return "no calibration digest";
  return {};
}
std::string checkTracking(const v1::TrackingReferenceRecord& r, const std::string& markerId) {
  if (!unitQuat(r.q_c_p()) || !unitQuat(r.q_a_p()) || !unitQuat(r.q_c_a_t0()))
    return "a reference quaternion is missing or not a finite unit quaternion";
  if (r.side() != v1::HIP_SIDE_LEFT && r.side() != v1::HIP_SIDE_RIGHT) return "hip side missing or unknown";
  if (!validInclinationDeg(r.native_inclination_deg()) || !validAnteversionDeg(r.native_anteversion_deg()))
    return "native angles not finite or out of range (inclination [0, 90], anteversion [-60, 60] deg)";
  if (r.has_target()) {
    if (!r.has_target_radiographic() || !validInclinationDeg(r.target_radiographic().inclination_deg()) ||
        !validAnteversionDeg(r.target_radiographic().anteversion_deg()))
      return "target not finite or out of range (inclination [0, 90], anteversion [-60, 60] deg)";
  }
  if (r.marker_id() != markerId) return "made with marker " + r.marker_id() + ", not " + markerId;
  if (r.calibration_digest().empty() || r.registration_digest().empty()) return "no calibration or registration digest";
  return {};
}

}  // namespace

bool validInclinationDeg(double v) { return std::isfinite(v) && v >= 0.0 && v <= 90.0; }
bool validAnteversionDeg(double v) { return std::isfinite(v) && v >= -60.0 && v <= 60.0; }

Result<StateKey> loadOrCreateStateKey(const std::filesystem::path& path) {
  if (sodium_init() < 0) return Error(ErrorCode::kInternal, "libsodium failed to initialise");
  StateKey key;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno != ENOENT) return errnoError(ErrorCode::kIo, "cannot stat state key " + path.string());
    std::error_code ec;
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) return errnoError(ErrorCode::kIo, "cannot create state key " + path.string());
    randombytes_buf(key.bytes.data(), key.bytes.size());
    const bool ok = ::write(fd, key.bytes.data(), key.bytes.size()) == static_cast<ssize_t>(key.bytes.size()) &&
                    ::fsync(fd) == 0;
    const int err = errno;
    ::close(fd);
    if (!ok) {
      ::unlink(path.c_str());
      return errnoError(ErrorCode::kIo, "cannot write state key " + path.string(), err);
    }
  } else {
    if (st.st_mode & (S_IROTH | S_IWOTH | S_IWGRP))
      return Error(ErrorCode::kPrecondition, "state key " + path.string() +
                                                 " is readable or writable by others: chmod 600 it (or 640 for a group)");
    auto text = readFile(path, 64);
    if (!text.ok()) return text.error().wrap("reading the state key");
    if (text->size() != key.bytes.size())
      return Error(ErrorCode::kCorrupt, "state key " + path.string() + " is " + std::to_string(text->size()) +
                                            " bytes, not " + std::to_string(key.bytes.size()));
    std::copy(text->begin(), text->end(), key.bytes.begin());
  }
  unsigned char h[crypto_hash_sha256_BYTES];
  crypto_hash_sha256(h, key.bytes.data(), key.bytes.size());
  key.id = hex(h, 8);
  return key;
}

StateStore::StateStore(std::filesystem::path dir, StateOptions options, StateKey key, std::string bootId)
    : dir_(std::move(dir)), options_(std::move(options)), key_(std::move(key)), bootId_(std::move(bootId)) {}

Result<StateStore> StateStore::open(std::filesystem::path dir, StateOptions options) {
  std::error_code ec;
  for (const auto& sub : {dir / "calibration", dir / "revoked"}) {
    std::filesystem::create_directories(sub, ec);
    if (ec) return Error(ErrorCode::kIo, "cannot create state directory " + sub.string() + ": " + ec.message(), ec.value());
  }
  const auto keyPath = options.keyFile.empty() ? dir / "state.key" : options.keyFile;
  PAONAV_ASSIGN_OR_RETURN(StateKey key, loadOrCreateStateKey(keyPath));
  std::string boot = options.bootId.empty() ? readBootId() : options.bootId;
  return StateStore(std::move(dir), std::move(options), std::move(key), std::move(boot));
}

int64_t StateStore::unixNow() const { return options_.unixNow ? options_.unixNow() : unixSeconds(); }

std::string StateStore::digest(const google::protobuf::Message& record) {
  const std::string bytes = signedBytesOf(record);
  unsigned char h[crypto_hash_sha256_BYTES];
  crypto_hash_sha256(h, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
  return hex(h, sizeof(h));
}

std::string StateStore::sign(const google::protobuf::Message& record) const {
  const std::string bytes = signedBytesOf(record);
  unsigned char mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256(mac, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), key_.bytes.data());
  return hex(mac, sizeof(mac));
}

std::string StateStore::datedProblem(int64_t created, int64_t maxAgeS) const {
  const int64_t now = unixNow();
  if (created < kEarliestUnixS) return "dated " + std::to_string(created) + " (before 2020: a clock never set, or an edit)";
  if (created > now + options_.maxFutureS)
    return "dated " + std::to_string(created - now) + " s in the future (host clock or file wrong)";
  if (maxAgeS > 0 && now - created > maxAgeS)
    return "expired: made " + std::to_string((now - created) / 60) + " min ago, older than " +
           std::to_string(maxAgeS / 60) + " min";
  return {};
}

Status StateStore::write(const std::filesystem::path& path, std::string_view text) const {
  return options_.writeFile ? options_.writeFile(path, text) : writeFileAtomic(path, text);
}

Status StateStore::remove(const std::filesystem::path& path) const {
  if (options_.removeFile) return options_.removeFile(path);
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (ec) return Error(ErrorCode::kIo, "cannot remove " + path.string() + ": " + ec.message(), ec.value());
  return okStatus();
}

template <typename T>
Loaded<T> StateStore::load(const std::filesystem::path& path, const std::function<std::string(const T&)>& check) const {
  Loaded<T> out;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return out;
  auto text = readFile(path, kMaxStateFileBytes);
  if (!text.ok()) {
    out.problem = path.string() + ": " + text.error().describe();
    return out;
  }
  auto refuse = [&](const std::string& why) {
    // The parser's message may quote the content: escaped too.
    out.problem = path.string() + ": refused (" + escapeForLog(why, 300) + "); content \"" + escapeForLog(*text) + "\"";
    return out;
  };
  T record;
  if (auto st = fromJson(*text, &record); !st.ok()) return refuse("not a " + record.GetDescriptor()->full_name() + ": " + st.error().message);
  if (record.format() != kFormat)
    return refuse("unknown format " + std::to_string(record.format()) + ", this paonavd reads " + std::to_string(kFormat));
  if (!record.has_integrity() || record.integrity().hmac_sha256().empty()) return refuse("no integrity tag");
  if (record.integrity().key_id() != key_.id)
    return refuse("signed with key " + record.integrity().key_id() + ", this host's state key is " + key_.id);
  const std::string want = sign(record);
  const std::string& got = record.integrity().hmac_sha256();
  if (got.size() != want.size() || sodium_memcmp(got.data(), want.data(), want.size()) != 0)
    return refuse("integrity tag does not match the content: the file was edited or damaged");
  if (auto why = check(record); !why.empty()) return refuse(why);
  out.record = std::move(record);
  return out;
}

template <typename T>
Status StateStore::save(const std::filesystem::path& path, T record, const std::function<std::string(const T&)>& check) const {
  record.set_format(kFormat);
  if (auto why = check(record); !why.empty())
    return Error(ErrorCode::kInvalidArgument, "not saving " + path.filename().string() + ": " + why);
  record.clear_integrity();
  record.mutable_integrity()->set_key_id(key_.id);
  record.mutable_integrity()->set_hmac_sha256(sign(record));
  PAONAV_ASSIGN_OR_RETURN(std::string json, toJson(record, true));
  return write(path, json + "\n");
}

std::filesystem::path StateStore::calibrationPath(const std::string& markerId) const {
  return dir_ / "calibration" / ("marker-" + markerId + ".json");
}

Loaded<v1::CalibrationRecord> StateStore::loadCalibration() const {
  return load<v1::CalibrationRecord>(calibrationPath(options_.markerId), [this](const v1::CalibrationRecord& r) {
    if (auto why = checkCalibration(r, options_.markerId); !why.empty()) return why;
    return datedProblem(r.created_unix_s(), 0);
  });
}

Loaded<v1::RegistrationRecord> StateStore::loadRegistration() const {
  return load<v1::RegistrationRecord>(registrationPath(), [this](const v1::RegistrationRecord& r) {
    if (auto why = checkRegistration(r, options_.markerId); !why.empty()) return why;
    return datedProblem(r.created_unix_s(), 0);
  });
}

Loaded<v1::TrackingReferenceRecord> StateStore::loadTracking() const {
  return load<v1::TrackingReferenceRecord>(trackingPath(), [this](const v1::TrackingReferenceRecord& r) {
    if (auto why = checkTracking(r, options_.markerId); !why.empty()) return why;
    if (auto why = datedProblem(r.created_unix_s(), options_.t0MaxAgeS); !why.empty()) return "t0 " + why;
    std::error_code ec;
    if (std::filesystem::exists(dir_ / "revoked" / digest(r), ec)) return std::string("t0 revoked by a reset");
    if (options_.sameBootOnly && r.host_boot_id() != bootId_)
      return "t0 taken in another boot of the host (" + r.host_boot_id() + ", now " + bootId_ + ")";
    return std::string();
  });
}

Status StateStore::saveCalibration(const v1::CalibrationRecord& r) const {
  return save<v1::CalibrationRecord>(calibrationPath(options_.markerId), r,
                                     [this](const v1::CalibrationRecord& x) { return checkCalibration(x, options_.markerId); });
}
Status StateStore::saveRegistration(const v1::RegistrationRecord& r) const {
  return save<v1::RegistrationRecord>(registrationPath(), r,
                                      [this](const v1::RegistrationRecord& x) { return checkRegistration(x, options_.markerId); });
}
Status StateStore::saveTracking(const v1::TrackingReferenceRecord& r) const {
  PAONAV_TRY(save<v1::TrackingReferenceRecord>(trackingPath(), r, [this](const v1::TrackingReferenceRecord& x) {
    return checkTracking(x, options_.markerId);
  }));
  // The revocations were for t0s that this one replaces on disk.
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir_ / "revoked", ec)) std::filesystem::remove(e.path(), ec);
  return okStatus();
}

Status StateStore::removeCalibration() const { return remove(calibrationPath(options_.markerId)); }
Status StateStore::removeRegistration() const { return remove(registrationPath()); }

Status StateStore::removeTracking(const v1::TrackingReferenceRecord* current, bool* revoked) const {
  if (revoked) *revoked = false;
  auto st = remove(trackingPath());
  if (st.ok() || !current) return st;
  // The file stays: make sure it is never restored.
  v1::TrackingReferenceRecord r = *current;
  r.set_format(kFormat);
  const std::string note = "{\"revoked_unix_s\": " + std::to_string(unixNow()) + "}\n";
  auto tomb = write(dir_ / "revoked" / digest(r), note);
  if (!tomb.ok())
    return Error(ErrorCode::kIo, st.error().message + "; revoking it failed too: " + tomb.error().message);
  if (revoked) *revoked = true;
  return okStatus();
}

}  // namespace paonav::daemon
