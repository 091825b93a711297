// Validation study files (paonav-validate --study FILE): the TOML parser,
// parseStudy, and the scenario each accepted case runs on.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/config.h"
#include "paonav/validate/study.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto doc = paonav::parseToml(paonav::fuzz::asText(data, size), "study.toml");
  if (!doc.ok()) return 0;
  auto study = paonav::validate::parseStudy(*doc);
  if (!study.ok()) return 0;
  // A study may list many cases; each builds a scenario (trajectory
  // generation), so a few are enough to reach that code.
  size_t n = 0;
  for (const auto& c : study->cases) {
    if (n++ == 4) break;
    (void)paonav::validate::scenarioForCase(*study, c);
  }
  return 0;
}
