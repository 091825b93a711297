#pragma once
// What paonavd remembers across restarts, under its state directory, one
// protobuf-JSON file each, written atomically (writeFileAtomic: temp file,
// fsync, rename, fsync of the directory):
//   calibration/marker-<id>.json   paonav.v1.CalibrationRecord (per marker id)
//   registration.json              paonav.v1.RegistrationRecord
//   tracking.json                  paonav.v1.TrackingReferenceRecord (t0)
//   revoked/<digest>               a reset that could not remove tracking.json
//   state.key                      the host key (default path, 0600)
//
// Every record is tagged with an HMAC-SHA256 under the host key and checked
// on load with the same rules as the commands that made it: format known,
// quaternions finite and unit, angles in range, side valid, marker id the
// configured one, dated neither in the future nor (t0) older than its
// maximum age. A file that fails any of these is reported (the reason, and
// its first bytes escaped for the journal) and treated as absent; it is
// never fatal. The chain calibration -> registration -> t0 is bound by the
// digests each record carries of the ones it was made with (checked by the
// Workflow, which knows which calibration is current).

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "paonav/common/escape.h"
#include "paonav/common/result.h"
#include "paonav/v1/state.pb.h"

namespace paonav::daemon {

// The host key that signs the state files: 32 random bytes in a file of
// mode 0600 (created when absent), identified by the first 16 hex digits of
// its SHA-256 so a file signed by another host's key says so.
struct StateKey {
  std::array<unsigned char, 32> bytes{};
  std::string id;
};
// Reads the key file, or creates it (O_EXCL, 0600, fsync) when it does not
// exist. A key file readable or writable by others, or not 32 bytes, is refused.
Result<StateKey> loadOrCreateStateKey(const std::filesystem::path& path);

struct StateOptions {
  std::string markerId = "7";             // records of another marker are refused
  std::filesystem::path keyFile;          // empty: <dir>/state.key
  int64_t t0MaxAgeS = 12 * 3600;          // [state] t0_max_age_h
  int64_t maxFutureS = 300;               // clock skew tolerated on created_unix_s
  // Refuse a t0 taken before the host rebooted ([state] same_boot_only).
  // Off by default: a t0 cannot be re-taken once the fragment is cut, so a
  // power cut must not end navigation; the age limit and the digest chain
  // bound what a resumed t0 can be.
  bool sameBootOnly = false;
  std::string bootId;                     // empty: /proc/sys/kernel/random/boot_id
  std::function<int64_t()> unixNow;       // empty: the system clock
  // Test seams for the file operations (empty: writeFileAtomic, std::filesystem::remove).
  std::function<Status(const std::filesystem::path&, std::string_view)> writeFile;
  std::function<Status(const std::filesystem::path&)> removeFile;
};

template <typename T>
struct Loaded {
  std::optional<T> record;    // present and valid
  std::string problem;        // non-empty: the file existed and was ignored, why
};

class StateStore {
 public:
  // Creates the directory (and calibration/, revoked/) if needed and loads or
  // creates the host key.
  static Result<StateStore> open(std::filesystem::path dir, StateOptions options);

  const std::filesystem::path& dir() const { return dir_; }
  const StateOptions& options() const { return options_; }
  const std::string& keyId() const { return key_.id; }
  const std::string& bootId() const { return bootId_; }
  int64_t unixNow() const;

  std::filesystem::path calibrationPath(const std::string& markerId) const;
  std::filesystem::path registrationPath() const { return dir_ / "registration.json"; }
  std::filesystem::path trackingPath() const { return dir_ / "tracking.json"; }

  Loaded<v1::CalibrationRecord> loadCalibration() const;
  Loaded<v1::RegistrationRecord> loadRegistration() const;
  Loaded<v1::TrackingReferenceRecord> loadTracking() const;

  // Validates (content rules, not age), signs and writes atomically.
  Status saveCalibration(const v1::CalibrationRecord& record) const;
  Status saveRegistration(const v1::RegistrationRecord& record) const;
  // A new t0 also clears the revocations of old ones (best effort).
  Status saveTracking(const v1::TrackingReferenceRecord& record) const;

  // Removing a file that does not exist is success.
  Status removeCalibration() const;
  Status removeRegistration() const;
  // When tracking.json cannot be removed, its record is revoked instead
  // (revoked/<digest>): loadTracking then refuses it. Fails only when
  // neither worked; `revoked` says which way it went.
  Status removeTracking(const v1::TrackingReferenceRecord* current, bool* revoked = nullptr) const;

  // SHA-256 (hex) of a record's content (integrity cleared): the binding
  // between a registration or t0 and the records it was made with.
  static std::string digest(const google::protobuf::Message& record);

 private:
  StateStore(std::filesystem::path dir, StateOptions options, StateKey key, std::string bootId);
  template <typename T>
  Loaded<T> load(const std::filesystem::path& path, const std::function<std::string(const T&)>& check) const;
  template <typename T>
  Status save(const std::filesystem::path& path, T record, const std::function<std::string(const T&)>& check) const;
  std::string sign(const google::protobuf::Message& record) const;
  std::string datedProblem(int64_t createdUnixS, int64_t maxAgeS) const;
  Status write(const std::filesystem::path& path, std::string_view text) const;
  Status remove(const std::filesystem::path& path) const;

  std::filesystem::path dir_;
  StateOptions options_;
  StateKey key_;
  std::string bootId_;
};

// The ranges a command accepts, and so a restored record (radiographic, degrees).
bool validInclinationDeg(double v);
bool validAnteversionDeg(double v);

}  // namespace paonav::daemon
