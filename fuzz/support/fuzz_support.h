#pragma once
// What the fuzz targets share: a scratch directory for decoders that read a
// path (the bytes go to a file first, as an operator's file would), and the
// split of one input into several messages for decoders that keep state
// from message to message (a link's sequence, the workflow's state machine).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace paonav::fuzz {

// The whole input as text (the TOML, YAML, JSON and key-file targets).
inline std::string_view asText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// For a target that reads several kinds of file: the first byte picks which,
// the rest is the file. Nothing for an empty input.
struct Selected {
  uint8_t selector;
  std::string_view text;
};
inline std::optional<Selected> selectByFirstByte(const uint8_t* data, size_t size) {
  if (size == 0) return std::nullopt;
  return Selected{data[0], asText(data + 1, size - 1)};
}

// A private directory for this process (under $TMPDIR, or /dev/shm when it
// exists: no disk writes per execution), created on first use and removed at
// exit. Aborts when it cannot be created: a fuzzer without it tests nothing.
const std::filesystem::path& scratchDir();

// Writes bytes to scratchDir()/name with the given mode (replacing it) and
// returns the path. Aborts on failure, as above.
std::filesystem::path writeScratchFile(const std::string& name, std::string_view bytes, unsigned mode = 0600);

// One input as a sequence of messages: each is a 2-byte little-endian length
// and that many bytes; a short tail is the last message. At most maxMessages.
std::vector<std::string_view> splitMessages(const uint8_t* data, size_t size, size_t maxMessages = 64);

// The inverse, for the seed generator: length-prefixed concatenation.
std::string joinMessages(const std::vector<std::string>& messages);

// Silences paonav's log and libprotobuf's (a decoder that logs each refusal
// would spend the run writing to stderr); PAONAV_FUZZ_LOG=1 keeps them, to
// see why an input was refused. Every target's LLVMFuzzerInitialize
// (support/fuzz_init.cpp, linked into each one) calls it.
void quietLogs();

}  // namespace paonav::fuzz
