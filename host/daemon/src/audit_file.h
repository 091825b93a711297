#pragma once
// One append-only JSON-lines file of the audit log, rotated by size: past
// maxBytes it becomes <file>.1 (older ones shift up to .keep, the oldest is
// deleted). Every line is one write(2) on an O_APPEND descriptor, so a crash
// never leaves half a line and a line is never split between two files.
#include <cstdint>
#include <filesystem>
#include <string>

#include "paonav/common/result.h"

namespace paonav::daemon {

class AuditFile {
 public:
  AuditFile(std::filesystem::path path, uint64_t maxBytes, int keep);
  ~AuditFile();
  AuditFile(const AuditFile&) = delete;
  AuditFile& operator=(const AuditFile&) = delete;

  // Opens (creating the directory) if not open yet.
  Status open();
  // Appends one whole line (ending in '\n'), rotating first when it would
  // take the file past maxBytes; durable: fdatasync before returning.
  Status append(const std::string& line, bool durable);
  const std::filesystem::path& path() const { return path_; }

 private:
  Status rotate();

  std::filesystem::path path_;
  uint64_t maxBytes_;
  int keep_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

}  // namespace paonav::daemon
