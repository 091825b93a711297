#include "client.h"

#include "paonav/common/clock.h"
#include "paonav/common/curve_keys.h"
#include "paonav/common/escape.h"
#include "paonav/common/proto_util.h"

namespace paonav::cli {

Result<SocketOptions> clientSocketOptions(const Target& target) {
  SocketOptions o;
  if (target.plaintext) return o;
  if (target.keyFile.empty() || target.serverKeyFile.empty())
    return Error(ErrorCode::kInvalidArgument,
                 "paonavd's links are CURVE-encrypted: give --key (this client's NAME.key) and --server-key "
                 "(paonavd's .pub), or PAONAV_KEY / PAONAV_SERVER_KEY; --plaintext only for a daemon run with "
                 "--plaintext. Make keys with `paonav keygen` (see deploy/SECURITY.md)");
  auto own = readSecretKeyFile(target.keyFile);
  if (!own.ok()) return own.error().wrap("--key");
  auto server = readPublicKeyFile(target.serverKeyFile);
  if (!server.ok()) return server.error().wrap("--server-key");
  CurveKeys k = own->keys;
  k.serverKey = server->publicKey;
  o.curve = k;
  return o;
}

Result<Client> Client::connect(const Target& target) {
  PAONAV_ASSIGN_OR_RETURN(SocketOptions options, clientSocketOptions(target));
  PAONAV_ASSIGN_OR_RETURN(Requester r, Requester::connect(target.commandEndpoint(), options));
  Client c(target, std::move(r));
  c.nextId_ = newSessionId() & 0xffffffffu;
  return c;
}

Result<v1::CommandReply> Client::send(v1::Command command) { return send(std::move(command), target_.timeoutMs); }

Result<v1::CommandReply> Client::send(v1::Command command, int timeoutMs) {
  const uint64_t id = nextId_++;
  command.set_request_id(id);
  auto* h = command.mutable_header();
  h->set_device_id("paonav-cli");
  h->set_role(v1::DEVICE_ROLE_CLIENT);
  h->set_publish_time_ns(MonotonicClock::instance().now());
  auto bytes = req_.request(command.SerializeAsString(), timeoutMs);
  if (!bytes.ok()) {
    if (bytes.error().code == ErrorCode::kTimeout)
      return Error(ErrorCode::kTimeout, "paonavd did not answer at " + target_.commandEndpoint() + " within " +
                                            std::to_string(timeoutMs) + " ms (is it running? --host/--command-port; " +
                                            (target_.plaintext ? "a CURVE daemon ignores plaintext clients"
                                                               : "is this key on its allow-list with role command, and "
                                                                 "--server-key its key?") + ")");
    return bytes.error().wrap(target_.commandEndpoint());
  }
  v1::CommandReply reply;
  PAONAV_TRY(parseMessage(*bytes, &reply, 16 << 20));
  if (reply.request_id() != id && reply.request_id() != 0)
    return Error(ErrorCode::kCorrupt, "reply to another request (id " + std::to_string(reply.request_id()) + ")");
  return reply;
}

std::string replyCodeText(v1::ReplyCode code) {
  std::string n = v1::ReplyCode_Name(code);
  const std::string prefix = "REPLY_CODE_";
  if (n.rfind(prefix, 0) == 0) n = n.substr(prefix.size());
  return n;
}

std::string describeReply(const v1::CommandReply& reply) {
  // Escaped as the nav line is: the message may quote what a device sent.
  std::string s = replyCodeText(reply.code()) + ": " + escapeForLog(reply.message(), 2000);
  if (!reply.argument().empty()) s += " [argument: " + escapeForLog(reply.argument()) + "]";
  return s;
}

int exitCodeFor(const v1::CommandReply& reply) { return reply.code() == v1::REPLY_CODE_OK ? 0 : 1; }

}  // namespace paonav::cli
