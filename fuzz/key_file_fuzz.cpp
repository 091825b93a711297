// CURVE key files (written by `paonav keygen`, named in every program's
// [security]): a secret key file (mode 0600), a public key file and an
// allow-list, read from disk as the programs read them. The first byte
// picks which.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/common/curve_keys.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto in = paonav::fuzz::selectByFirstByte(data, size);
  if (!in) return 0;
  switch (in->selector % 3) {
    case 0:
      (void)paonav::readSecretKeyFile(paonav::fuzz::writeScratchFile("host.key", in->text, 0600));
      break;
    case 1:
      (void)paonav::readPublicKeyFile(paonav::fuzz::writeScratchFile("host.pub", in->text));
      break;
    default:
      (void)paonav::readAllowList(paonav::fuzz::writeScratchFile("allow.toml", in->text));
      break;
  }
  return 0;
}
