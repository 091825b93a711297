// tracker.toml: the TOML parser and readTrackerConfig, as paonav-tracker
// reads its --config.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/config.h"
#include "paonav/tracker/tracker_app.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto doc = paonav::parseToml(paonav::fuzz::asText(data, size), "tracker.toml");
  if (!doc.ok()) return 0;
  (void)paonav::tracker::readTrackerConfig(*doc);
  return 0;
}
