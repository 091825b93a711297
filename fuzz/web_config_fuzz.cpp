// web.toml: the TOML parser, readWebConfig and validateWebOptions, as
// paonav-web reads its --config.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/config.h"
#include "web_options.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto doc = paonav::parseToml(paonav::fuzz::asText(data, size), "web.toml");
  if (!doc.ok()) return 0;
  auto o = paonav::web::readWebConfig(*doc, {});
  if (o.ok()) (void)paonav::web::validateWebOptions(*o);
  return 0;
}
