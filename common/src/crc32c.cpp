#include "paonav/common/crc32c.h"

#include <isa-l/crc.h>

#include <algorithm>
#include <limits>

namespace paonav {

uint32_t crc32c(std::string_view bytes, uint32_t crc) {
  // ISA-L's crc32_iscsi takes and returns the register without the final
  // inversion the standard defines; inverting on both sides makes calls chain.
  uint32_t reg = ~crc;
  while (!bytes.empty()) {
    // Its length is an int: feed larger buffers in pieces.
    const size_t n = std::min<size_t>(bytes.size(), std::numeric_limits<int>::max() / 2);
    reg = crc32_iscsi(reinterpret_cast<unsigned char*>(const_cast<char*>(bytes.data())), static_cast<int>(n), reg);
    bytes.remove_prefix(n);
  }
  return ~reg;
}

}  // namespace paonav
