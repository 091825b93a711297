// Any bytes through the session recording reader
// (common/recording_format.h), as paonav-recording and paonav-replay read a
// file: the header, then every envelope to the end, and the summary.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/recording_format.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto reader = paonav::RecordingReader::fromBuffer(paonav::fuzz::asText(data, size));
  if (!reader.ok()) return 0;
  paonav::v1::RecordEnvelope e;
  uint64_t n = 0;
  while (reader->next(&e)) ++n;
  const auto& s = reader->stats();
  // What the reader accounts for is never more than it was given.
  if (s.bytes + s.skippedBytes + s.tornTailBytes > size) __builtin_trap();
  if (n != s.records) __builtin_trap();
  (void)reader->summary();
  return 0;
}
