// paonavd.toml: the TOML parser and readDaemonConfig, as paonavd reads its
// --config (loadDaemonConfig is loadToml + readDaemonConfig).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/config.h"
#include "paonav/daemon/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto doc = paonav::parseToml(paonav::fuzz::asText(data, size), "paonavd.toml");
  if (!doc.ok()) return 0;
  (void)paonav::daemon::readDaemonConfig(*doc);
  return 0;
}
