// paonavd's state files (StateStore: calibration/marker-7.json,
// registration.json, tracking.json), read from disk as paonavd reads them
// at start. The first byte picks the file and how the rest becomes it:
//   bits 0-1: which record (calibration, registration, t0);
//   bit 2 clear: the bytes are the file, as an attacker or a damaged disk
//     would leave it (the JSON parser, format and integrity checks);
//   bit 2 set: the bytes, if they parse as the record's JSON, are saved
//     through StateStore::save* first (its content checks run on them, and
//     what passes is signed with this host's key), so load's checks behind
//     the integrity tag (dates, revocation, boot) are reached too.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_support.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/state_store.h"

using namespace paonav;
using namespace paonav::daemon;

namespace {

std::string g_saved;  // what the store's last save wrote

const StateStore& store() {
  static const StateStore s = [] {
    StateOptions so;
    so.unixNow = [] { return int64_t{1800000000}; };
    so.bootId = "fuzz";
    so.sameBootOnly = true;
    so.writeFile = [](const std::filesystem::path&, std::string_view text) {
      g_saved = text;
      return okStatus();
    };
    auto opened = StateStore::open(fuzz::scratchDir() / "state", so);
    if (!opened.ok()) std::abort();
    return std::move(opened).value();
  }();
  return s;
}

template <typename T>
void loadOne(const std::filesystem::path& path, std::string_view text, bool sign,
             Status (StateStore::*save)(const T&) const, Loaded<T> (StateStore::*load)() const) {
  std::string bytes(text);
  if (sign) {
    T record;
    if (!fromJson(text, &record).ok()) return;
    if (!(store().*save)(record).ok()) return;
    bytes = g_saved;
  }
  fuzz::writeScratchFile(std::filesystem::relative(path, fuzz::scratchDir()).string(), bytes);
  (void)(store().*load)();
  std::error_code ec;
  std::filesystem::remove(path, ec);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto in = fuzz::selectByFirstByte(data, size);
  if (!in) return 0;
  const std::string_view text = in->text;
  const bool sign = in->selector & 4;
  switch (in->selector & 3) {
    case 0:
      loadOne(store().calibrationPath(store().options().markerId), text, sign, &StateStore::saveCalibration,
              &StateStore::loadCalibration);
      break;
    case 1:
      loadOne(store().registrationPath(), text, sign, &StateStore::saveRegistration,
              &StateStore::loadRegistration);
      break;
    default:
      loadOne(store().trackingPath(), text, sign, &StateStore::saveTracking, &StateStore::loadTracking);
      break;
  }
  return 0;
}
