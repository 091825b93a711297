#pragma once
// paonavd's append-only audit log (DESIGN §7): one JSON object per line,
//   {"t_unix_ns":..., "t_mono_ns":..., "kind":"command", ...fields}
// for every state-changing command (who, request id, reply, old and new
// values) and every security event (refused key, malformed message, refused
// state file, ...).
//
// Two files, both append-only (O_APPEND, one write(2) per whole line):
//  - `file` (audit.jsonl): everything, in order: commands (accepted and
//    refused), security events;
//  - the changes file (audit.changes.jsonl next to it): accepted commands
//    only. Nothing a refused client or an unauthenticated peer sends can
//    rotate it, so the record of what changed the workflow outlives any
//    flood of refusals (which can rotate the first file).
// fsync policy: accepted commands are fdatasync'ed (in both files) before
// write returns; refused commands and security events are not (a flood must
// not become a flood of syncs) and are rate limited per kind AND source
// (the authenticated key id and the peer address): a burst, then one per
// second; the count suppressed is carried in the source's next entry of
// that kind (`suppressed_before`). A new source's first entry is always
// written, so one peer's flood cannot hide another's. The sources are kept
// in a bounded table (least recently used forgotten first; a forgotten
// source with a pending count gets an "audit_suppressed" entry).
//
// Rotation by size, per file: when a line would take a file past maxBytes
// it is renamed to <file>.1 (older ones shift to .2 ... .keep, the oldest is
// deleted). A write that fails is reported to the caller (a health warning)
// and never throws: navigation goes on.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "paonav/common/bounded_table.h"
#include "paonav/common/clock.h"
#include "paonav/common/result.h"

namespace paonav::daemon {

struct AuditOptions {
  std::filesystem::path file;            // e.g. /var/lib/paonav/audit/audit.jsonl
  uint64_t maxBytes = 8u << 20;          // [audit] max_bytes
  int keep = 5;                          // [audit] keep: rotated files kept
  int burstPerKind = 20;                 // rate limit of non-durable entries, per kind and source
  double ratePerKindHz = 1.0;
  size_t maxSources = 4096;              // (kind, source) budgets remembered
};

class AuditFile;

// The changes file that goes with an audit log file: audit.jsonl ->
// audit.changes.jsonl in the same directory.
std::filesystem::path auditChangesFile(const std::filesystem::path& file);

class AuditLog {
 public:
  AuditLog(AuditOptions options, const Clock& clock);
  ~AuditLog();
  AuditLog(const AuditLog&) = delete;
  AuditLog& operator=(const AuditLog&) = delete;

  // Appends {"t_unix_ns", "t_mono_ns", "kind", ...fields} to the log file.
  // `fields` must be an object (else it goes under "fields"). Strings that
  // are not UTF-8 are written with U+FFFD in place of the bad bytes.
  // durable: synced and never limited (for what was accepted); otherwise
  // rate limited by kind and source (fields "key_id" and "peer").
  Status write(std::string_view kind, const nlohmann::json& fields, bool durable);
  // An accepted state-changing command: durable, in the log file and in the
  // changes file.
  Status writeChange(std::string_view kind, const nlohmann::json& fields);

  const std::filesystem::path& file() const { return options_.file; }
  std::filesystem::path changesFile() const { return auditChangesFile(options_.file); }
  uint64_t written() const { return written_; }  // lines, in both files
  uint64_t failures() const { return failures_; }
  uint64_t suppressed() const { return suppressedTotal_; }
  // The last write failure, empty while the last write succeeded.
  const std::string& lastError() const { return lastError_; }

 private:
  bool admit(const std::string& source, TimeNs now, uint64_t* suppressed);
  std::string line(std::string_view kind, const nlohmann::json& fields, TimeNs mono, uint64_t suppressed) const;
  Status append(AuditFile& file, const std::string& line, bool durable);

  struct Bucket {
    double tokens = 0;
    TimeNs last = 0;
    uint64_t suppressed = 0;
  };
  AuditOptions options_;
  const Clock& clock_;
  std::unique_ptr<AuditFile> log_, changes_;
  uint64_t written_ = 0, failures_ = 0, suppressedTotal_ = 0;
  std::string lastError_;
  BoundedTable<Bucket> buckets_;  // "kind|key_id@peer"
};

}  // namespace paonav::daemon
