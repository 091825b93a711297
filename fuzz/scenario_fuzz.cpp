// Scenario files (--camera sim:FILE, --i2c sim:FILE, paonav-scenario): the
// TOML parser and Scenario::fromToml, then what the simulated devices ask of
// a scenario that was accepted (ground truth, the IMU reading, occlusion,
// faults) at its start, middle and end.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/config.h"
#include "paonav/common/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto doc = paonav::parseToml(paonav::fuzz::asText(data, size), "scenario.toml");
  if (!doc.ok()) return 0;
  auto sc = paonav::Scenario::fromToml(*doc);
  if (!sc.ok()) return 0;
  const paonav::TimeNs end = sc->duration();
  for (paonav::TimeNs t : {paonav::TimeNs{0}, end / 2, end, sc->trackingStart()}) {
    (void)sc->truth(t);
    (void)sc->imuReading(t);
    (void)sc->occludedFraction(t);
    (void)sc->acetabularOrientation(t);
    (void)sc->faultsBetween(0, t);
  }
  return 0;
}
