// paonavd's audit trail: every security event and every state-changing
// command, logged at warn (events) and written to the AuditLog (DESIGN §7).
// A write failure is remembered for health and never stops the loop.
#include <nlohmann/json.hpp>

#include "paonav/common/log.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/daemon.h"
#include "paonav/daemon/state_store.h"

namespace paonav::daemon {

void Daemon::securityEvent(std::string_view kind, const AuditFields& fields) {
  std::string text(kind);
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, value] : fields) {
    text += " " + key + "=" + escapeForLog(value, 300);
    j[key] = value;
  }
  PAONAV_LOG(kWarn, "security") << text;
  if (audit_) {
    if (auto st = audit_->write(kind, j, false); !st.ok()) {
      if (auditProblem_.empty()) {
        PAONAV_LOG(kWarn, "audit") << st.error().message << " (navigation goes on)";
      }
      auditProblem_ = st.error().message;
    } else if (audit_->lastError().empty()) {
      auditProblem_.clear();
    }
  }
}

void Daemon::auditCommand(const v1::Command& c, const CommandOrigin& origin, std::string_view source,
                          const v1::CommandReply& reply, const nlohmann::json& before, const nlohmann::json& after) {
  nlohmann::json j = nlohmann::json::object();
  j["command"] = commandName(c);
  j["source"] = source;
  j["key_id"] = origin.keyId;
  j["peer"] = origin.peerAddress;
  j["sender_device"] = c.header().device_id();
  j["request_id"] = c.request_id();
  j["force"] = c.force();
  j["reply"] = v1::ReplyCode_Name(reply.code());
  j["message"] = reply.message();
  if (auto args = toJson(c, false); args.ok()) j["request"] = nlohmann::json::parse(*args, nullptr, false);
  // Old and new values of what changed (nothing, for a refused command).
  nlohmann::json oldValues = nlohmann::json::object(), newValues = nlohmann::json::object();
  for (const auto& [key, value] : after.items()) {
    const auto was = before.contains(key) ? before[key] : nlohmann::json(nullptr);
    if (was != value) {
      oldValues[key] = was;
      newValues[key] = value;
    }
  }
  j["old"] = oldValues;
  j["new"] = newValues;
  // Accepted: synced, and kept where no refusal can rotate it away. Refused:
  // limited per key and peer like a security event (counted, not synced), so
  // a client sending refusals cannot flood the disk or the log.
  const bool accepted = reply.code() == v1::REPLY_CODE_OK;
  if (auto st = accepted ? audit_->writeChange("command", j) : audit_->write("command", j, false); !st.ok()) {
    if (auditProblem_.empty()) {
      PAONAV_LOG(kWarn, "audit") << st.error().message << " (navigation goes on)";
    }
    auditProblem_ = st.error().message;
  } else {
    auditProblem_.clear();
  }
}

}  // namespace paonav::daemon
