#include "paonav/daemon/audit_log.h"

#include <algorithm>
#include <chrono>
#include <utility>
#include <vector>

#include "audit_file.h"

namespace paonav::daemon {

namespace {

// Who an entry is from, for its budget: the authenticated key id (empty on a
// plaintext link or for a refused key) and the peer address. A refused
// handshake's offered key is not part of it: anyone can offer a new key per
// attempt, not a new address.
std::string sourceOf(const nlohmann::json& fields) {
  auto text = [&](const char* k) {
    if (!fields.is_object()) return std::string();
    const auto it = fields.find(k);
    return it != fields.end() && it->is_string() ? it->get<std::string>() : std::string();
  };
  return text("key_id") + "@" + text("peer");
}

}  // namespace

std::filesystem::path auditChangesFile(const std::filesystem::path& file) {
  std::filesystem::path out = file;
  out.replace_filename(file.stem().string() + ".changes" + file.extension().string());
  return out;
}

AuditLog::AuditLog(AuditOptions options, const Clock& clock)
    : options_(std::move(options)), clock_(clock), buckets_(options_.maxSources) {
  log_ = std::make_unique<AuditFile>(options_.file, options_.maxBytes, options_.keep);
  changes_ = std::make_unique<AuditFile>(auditChangesFile(options_.file), options_.maxBytes, options_.keep);
  if (auto st = log_->open(); !st.ok()) lastError_ = st.error().message;  // retried at the next write
}

AuditLog::~AuditLog() {
  // Counts still pending would otherwise be lost with the process.
  const TimeNs mono = clock_.now();
  buckets_.forEach([&](const std::string& source, const Bucket& b) {
    if (b.suppressed > 0)
      (void)append(*log_, line("audit_suppressed", {{"source", source}, {"count", b.suppressed}}, mono, 0),
                   false);
  });
}

bool AuditLog::admit(const std::string& source, TimeNs now, uint64_t* suppressed) {
  bool fresh = false;
  std::vector<std::pair<std::string, uint64_t>> forgotten;
  Bucket& b = buckets_.touch(source, &fresh, [&](const std::string& key, const Bucket& old) {
    if (old.suppressed > 0) forgotten.emplace_back(key, old.suppressed);
  });
  for (const auto& [key, count] : forgotten)
    (void)append(*log_, line("audit_suppressed", {{"source", key}, {"count", count}}, now, 0), false);
  if (fresh) {
    b.tokens = options_.burstPerKind;
    b.last = now;
  }
  b.tokens =
      std::min<double>(options_.burstPerKind, b.tokens + nsToSec(now - b.last) * options_.ratePerKindHz);
  b.last = now;
  if (b.tokens < 1.0) {
    ++b.suppressed;
    ++suppressedTotal_;
    return false;
  }
  b.tokens -= 1.0;
  *suppressed = b.suppressed;
  b.suppressed = 0;
  return true;
}

std::string AuditLog::line(std::string_view kind, const nlohmann::json& fields, TimeNs mono,
                           uint64_t suppressed) const {
  nlohmann::json entry = nlohmann::json::object();
  entry["t_unix_ns"] = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
  entry["t_mono_ns"] = mono;
  entry["kind"] = kind;
  if (fields.is_object()) {
    for (const auto& [k, v] : fields.items())
      if (k != "t_unix_ns" && k != "t_mono_ns" && k != "kind") entry[k] = v;
  } else if (!fields.is_null()) {
    entry["fields"] = fields;
  }
  if (suppressed > 0) entry["suppressed_before"] = suppressed;
  return entry.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

Status AuditLog::append(AuditFile& file, const std::string& text, bool durable) {
  if (auto st = file.append(text, durable); !st.ok()) {
    ++failures_;
    lastError_ = st.error().message;
    return st;
  }
  ++written_;
  lastError_.clear();
  return okStatus();
}

Status AuditLog::write(std::string_view kind, const nlohmann::json& fields, bool durable) {
  const TimeNs mono = clock_.now();
  uint64_t suppressed = 0;
  if (!durable && !admit(std::string(kind) + "|" + sourceOf(fields), mono, &suppressed)) return okStatus();
  return append(*log_, line(kind, fields, mono, suppressed), durable);
}

Status AuditLog::writeChange(std::string_view kind, const nlohmann::json& fields) {
  const std::string text = line(kind, fields, clock_.now(), 0);
  // Both, even when the first fails: the changes file is the one that must hold it.
  const Status inLog = append(*log_, text, true);
  const Status inChanges = append(*changes_, text, true);
  if (!inChanges.ok()) return inChanges;
  if (!inLog.ok()) {
    lastError_ = inLog.error().message;
    return inLog;
  }
  return okStatus();
}

}  // namespace paonav::daemon
