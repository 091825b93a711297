#include "audit_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <system_error>

namespace paonav::daemon {

AuditFile::AuditFile(std::filesystem::path path, uint64_t maxBytes, int keep)
    : path_(std::move(path)), maxBytes_(maxBytes), keep_(std::max(0, keep)) {}

AuditFile::~AuditFile() {
  if (fd_ >= 0) ::close(fd_);
}

Status AuditFile::open() {
  if (fd_ >= 0) return okStatus();
  std::error_code ec;
  if (path_.has_parent_path()) std::filesystem::create_directories(path_.parent_path(), ec);
  // 0640: the audit trail names key ids and peers; the service group may read it.
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0640);
  if (fd_ < 0) return errnoError(ErrorCode::kIo, "cannot open audit log " + path_.string());
  struct stat st {};
  size_ = ::fstat(fd_, &st) == 0 ? static_cast<uint64_t>(st.st_size) : 0;
  return okStatus();
}

Status AuditFile::rotate() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  const std::string base = path_.string();
  std::error_code ec;
  if (keep_ == 0) {
    std::filesystem::remove(path_, ec);
  } else {
    std::filesystem::remove(base + "." + std::to_string(keep_), ec);
    for (int i = keep_ - 1; i >= 1; --i) {
      const std::string from = base + "." + std::to_string(i);
      if (std::filesystem::exists(from, ec))
        std::filesystem::rename(from, base + "." + std::to_string(i + 1), ec);
    }
    std::filesystem::rename(path_, base + ".1", ec);
    if (ec) return Error(ErrorCode::kIo, "cannot rotate audit log " + base + ": " + ec.message(), ec.value());
  }
  return open();
}

Status AuditFile::append(const std::string& line, bool durable) {
  PAONAV_TRY(open());
  if (maxBytes_ > 0 && size_ > 0 && size_ + line.size() > maxBytes_) PAONAV_TRY(rotate());
  const ssize_t n = ::write(fd_, line.data(), line.size());
  if (n != static_cast<ssize_t>(line.size())) {
    Error e = n < 0 ? errnoError(ErrorCode::kIo, "cannot write audit log " + path_.string())
                    : Error(ErrorCode::kIo, "short write to audit log " + path_.string());
    ::close(fd_);  // reopened at the next entry (e.g. after the disk was freed)
    fd_ = -1;
    return e;
  }
  size_ += line.size();
  if (durable && ::fdatasync(fd_) != 0)
    return errnoError(ErrorCode::kIo, "cannot sync audit log " + path_.string());
  return okStatus();
}

}  // namespace paonav::daemon
