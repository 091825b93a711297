#pragma once
// CRC32C (Castagnoli, the iSCSI polynomial 0x1EDC6F41, reflected), as
// RFC 3720 defines it: crc32c("123456789") == 0xE3069283. Computed by Intel's
// ISA-L (Debian libisal-dev), which uses the SSE4.2 / ARMv8 CRC instructions
// where the CPU has them.

#include <cstdint>
#include <string_view>

namespace paonav {

// `crc` continues a previous call: crc32c(b, crc32c(a)) == crc32c(a + b).
uint32_t crc32c(std::string_view bytes, uint32_t crc = 0);

}  // namespace paonav
