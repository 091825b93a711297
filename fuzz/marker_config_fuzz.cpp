// The marker's two TOML files: marker.toml (applyConfig, as paonav-marker
// reads its --config) and the BNO055 calibration profile it saves and
// restores (CalibrationProfile::fromToml). The first byte picks which.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/config.h"
#include "paonav/marker/bno055/calibration_profile.h"
#include "paonav/marker/marker_options.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto in = paonav::fuzz::selectByFirstByte(data, size);
  if (!in) return 0;
  if (in->selector & 1) {
    auto p = paonav::marker::bno055::CalibrationProfile::fromToml(in->text, "profile.toml");
    // A profile that was read is written back to the chip's registers.
    if (p.ok()) (void)p->toRegisters();
    return 0;
  }
  auto doc = paonav::parseToml(in->text, "marker.toml");
  if (!doc.ok()) return 0;
  paonav::marker::MarkerOptions opts;
  (void)paonav::marker::applyConfig(*doc, &opts);
  return 0;
}
