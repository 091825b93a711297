#include "paonav/common/result.h"

#include <cstring>

namespace paonav {

const char* errorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return "invalid-argument";
    case ErrorCode::kOutOfRange: return "out-of-range";
    case ErrorCode::kNotFound: return "not-found";
    case ErrorCode::kUnavailable: return "unavailable";
    case ErrorCode::kTimeout: return "timeout";
    case ErrorCode::kIo: return "io";
    case ErrorCode::kCorrupt: return "corrupt";
    case ErrorCode::kPrecondition: return "precondition";
    case ErrorCode::kDegenerate: return "degenerate";
    case ErrorCode::kUnsupported: return "unsupported";
    case ErrorCode::kInternal: return "internal";
  }
  return "unknown";
}

std::string Error::describe() const {
  std::string s = std::string(errorCodeName(code)) + ": " + message;
  if (sysErrno != 0) s += std::string(" (") + std::strerror(sysErrno) + ")";
  return s;
}

Error Error::wrap(const std::string& context) const {
  return Error(code, context + ": " + message, sysErrno);
}

Error errnoError(ErrorCode code, const std::string& what, int err) {
  return Error(code, what, err);
}

}  // namespace paonav
