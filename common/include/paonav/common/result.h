#pragma once
// The one error policy of paonav (DESIGN §6): hardware, I/O, parsing and
// algorithms return Result<T>; exceptions are caught at program edges only.
// Modelled on std::expected (C++23) so the switch is mechanical later.

#include <cerrno>
#include <string>
#include <utility>
#include <variant>

namespace paonav {

enum class ErrorCode {
  kInvalidArgument,   // caller passed something malformed (NaN, wrong size, bad key)
  kOutOfRange,        // value outside its allowed range
  kNotFound,          // file, device, camera or key absent
  kUnavailable,       // device not answering now (NACK, EAGAIN, no peer)
  kTimeout,           // an operation did not complete in time
  kIo,                // OS-level I/O failure (errno in Error::sysErrno)
  kCorrupt,           // data failed a consistency check (checksum, norm, parse)
  kPrecondition,      // operation not allowed in the current state
  kDegenerate,        // numerically ill-posed input (e.g. parallel rotation axes)
  kUnsupported,       // feature not available in this build or on this device
  kInternal,
};

const char* errorCodeName(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
  int sysErrno = 0;  // errno when the cause was a system call, else 0

  Error() = default;
  Error(ErrorCode c, std::string msg, int err = 0) : code(c), message(std::move(msg)), sysErrno(err) {}

  // "invalid-argument: quaternion is not unit (norm 0.8)"
  std::string describe() const;
  // Prefix context: Error{...}.wrap("reading /dev/i2c-1") -> "reading /dev/i2c-1: ..."
  Error wrap(const std::string& context) const;
};

// Builds an Error from errno after a failed system call.
Error errnoError(ErrorCode code, const std::string& what, int err = errno);

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T valueOr(T fallback) const { return ok() ? value() : std::move(fallback); }

  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

using Status = Result<void>;

inline Status okStatus() { return {}; }

}  // namespace paonav

// Propagate an error from an expression returning Result<...>.
#define PAONAV_TRY(expr)                        \
  do {                                          \
    auto paonav_try_r_ = (expr);                \
    if (!paonav_try_r_.ok()) return paonav_try_r_.error(); \
  } while (0)

#define PAONAV_CONCAT_INNER(a, b) a##b
#define PAONAV_CONCAT(a, b) PAONAV_CONCAT_INNER(a, b)
// PAONAV_ASSIGN_OR_RETURN(auto x, makeX());
#define PAONAV_ASSIGN_OR_RETURN(decl, expr)                         \
  auto PAONAV_CONCAT(paonav_r_, __LINE__) = (expr);                 \
  if (!PAONAV_CONCAT(paonav_r_, __LINE__).ok())                     \
    return PAONAV_CONCAT(paonav_r_, __LINE__).error();              \
  decl = std::move(PAONAV_CONCAT(paonav_r_, __LINE__)).value()
