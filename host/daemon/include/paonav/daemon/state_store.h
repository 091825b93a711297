#pragma once
// What paonavd remembers across restarts, under its state directory, one
// protobuf-JSON file each, written atomically (writeFileAtomic: temp file,
// fsync, rename, fsync of the directory):
//   calibration/marker-<id>.json   paonav.v1.CalibrationRecord (per marker id)
//   registration.json              paonav.v1.RegistrationRecord
//   tracking.json                  paonav.v1.TrackingReferenceRecord (t0)
// A file that cannot be parsed or fails validation is reported (error
// message naming the file) and treated as absent; it is never fatal.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "paonav/common/result.h"
#include "paonav/v1/state.pb.h"

namespace paonav::daemon {

template <typename T>
struct Loaded {
  std::optional<T> record;    // present and valid
  std::string problem;        // non-empty: the file existed and was ignored, why
};

class StateStore {
 public:
  explicit StateStore(std::filesystem::path dir) : dir_(std::move(dir)) {}
  // Creates the directory (and calibration/) if needed.
  Status prepare() const;
  const std::filesystem::path& dir() const { return dir_; }

  std::filesystem::path calibrationPath(const std::string& markerId) const;
  std::filesystem::path registrationPath() const { return dir_ / "registration.json"; }
  std::filesystem::path trackingPath() const { return dir_ / "tracking.json"; }

  Loaded<v1::CalibrationRecord> loadCalibration(const std::string& markerId) const;
  Loaded<v1::RegistrationRecord> loadRegistration() const;
  Loaded<v1::TrackingReferenceRecord> loadTracking() const;

  Status saveCalibration(const v1::CalibrationRecord& record) const;
  Status saveRegistration(const v1::RegistrationRecord& record) const;
  Status saveTracking(const v1::TrackingReferenceRecord& record) const;

  // Removing a file that does not exist is success.
  Status removeCalibration(const std::string& markerId) const;
  Status removeRegistration() const;
  Status removeTracking() const;

 private:
  std::filesystem::path dir_;
};

}  // namespace paonav::daemon
