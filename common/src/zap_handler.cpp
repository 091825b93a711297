#include "paonav/common/zap_handler.h"

#include <zmq.h>

#include <algorithm>
#include <chrono>
#include <memory>

#include "paonav/common/log.h"
#include "paonav/common/transport.h"

namespace paonav {
namespace {

constexpr const char* kZapEndpoint = "inproc://zeromq.zap.01";
constexpr size_t kMaxEvents = 256;
constexpr int64_t kLogEveryMs = 10000;

int64_t steadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string z85(const std::string& raw) {
  if (raw.size() != 32) return {};
  char out[41] = {0};
  zmq_z85_encode(out, reinterpret_cast<const uint8_t*>(raw.data()), raw.size());
  return out;
}

// Reads one multipart message; false on timeout or error.
bool recvParts(void* s, std::vector<std::string>* parts) {
  parts->clear();
  for (;;) {
    zmq_msg_t m;
    zmq_msg_init(&m);
    if (zmq_msg_recv(&m, s, 0) < 0) {
      zmq_msg_close(&m);
      return false;
    }
    parts->emplace_back(static_cast<const char*>(zmq_msg_data(&m)), zmq_msg_size(&m));
    const bool more = zmq_msg_more(&m);
    zmq_msg_close(&m);
    if (!more) return true;
  }
}

void sendParts(void* s, const std::vector<std::string>& parts) {
  for (size_t i = 0; i < parts.size(); ++i)
    zmq_send(s, parts[i].data(), parts[i].size(), i + 1 < parts.size() ? ZMQ_SNDMORE : 0);
}

}  // namespace

Result<ZapHandler*> ZapHandler::instance() {
  // The context first: statics die in reverse order, and terminating the
  // context waits for the handler's socket to close.
  (void)sharedContext();
  static std::mutex m;
  static std::unique_ptr<ZapHandler> handler;
  std::lock_guard<std::mutex> lock(m);
  if (!handler) {
    std::unique_ptr<ZapHandler> h(new ZapHandler());
    PAONAV_TRY(h->start());
    handler = std::move(h);
  }
  return handler.get();
}

Status ZapHandler::start() {
  socket_ = zmq_socket(sharedContext().handle(), ZMQ_REP);
  if (!socket_) return errnoError(ErrorCode::kIo, "creating the ZAP handler socket");
  const int linger = 0, timeoutMs = 100;
  zmq_setsockopt(socket_, ZMQ_LINGER, &linger, sizeof linger);
  zmq_setsockopt(socket_, ZMQ_RCVTIMEO, &timeoutMs, sizeof timeoutMs);
  if (zmq_bind(socket_, kZapEndpoint) != 0) {
    const int err = errno;
    zmq_close(socket_);
    socket_ = nullptr;
    return errnoError(ErrorCode::kUnavailable, std::string("binding the ZAP handler on ") + kZapEndpoint, err);
  }
  thread_ = std::thread([this] { run(); });
  return okStatus();
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (socket_) zmq_close(socket_);
}

void ZapHandler::setDomain(const std::string& domain, const std::vector<AllowedKey>& keys,
                           const std::vector<KeyRole>& roles) {
  Domain d;
  for (const auto& k : keys) d.keys[k.publicKey] = k;
  d.roles = roles;
  std::lock_guard<std::mutex> lock(mutex_);
  domains_[domain] = std::move(d);
}

size_t ZapHandler::trackedRefusers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lastLogged_.size();
}

std::vector<ZapEvent> ZapHandler::takeEvents() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<ZapEvent> out(events_.begin(), events_.end());
  events_.clear();
  return out;
}

bool ZapHandler::decide(const std::string& domain, const std::string& mechanism, const std::string& key,
                        std::string* userId, ZapEvent* refusal) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto d = domains_.find(domain);
  if (d == domains_.end()) {
    refusal->reason = "no allow-list for ZAP domain \"" + domain + "\"";
    return false;
  }
  if (mechanism != "CURVE") {
    refusal->reason = "mechanism " + mechanism + " is not CURVE";
    return false;
  }
  const auto k = d->second.keys.find(key);
  if (k == d->second.keys.end()) {
    refusal->reason = "key not on the allow-list";
    return false;
  }
  const auto& roles = d->second.roles;
  if (std::find(roles.begin(), roles.end(), k->second.role) == roles.end()) {
    refusal->keyId = k->second.id;
    refusal->reason = std::string("role ") + keyRoleName(k->second.role) + " may not use this socket";
    return false;
  }
  *userId = k->second.id;
  return true;
}

void ZapHandler::record(ZapEvent e) {
  ++refused_;
  const int64_t now = steadyMs();
  std::unique_lock<std::mutex> lock(mutex_);
  bool fresh = false;
  auto& [lastMs, suppressed] = lastLogged_.touch(e.domain + "|" + e.publicKey + "|" + e.address, &fresh);
  if (!fresh && now - lastMs < kLogEveryMs) {
    ++suppressed;
    return;
  }
  e.repeats = suppressed + 1;
  lastMs = now;
  suppressed = 0;
  if (events_.size() >= kMaxEvents) events_.pop_front();
  events_.push_back(e);
  lock.unlock();
  if (log_) {
    PAONAV_LOG(kWarn, "security") << "refused a " << e.mechanism << " client on " << e.domain << " from " << e.address
                                  << " (key " << (e.publicKey.empty() ? "none" : e.publicKey)
                                  << (e.keyId.empty() ? "" : ", id " + e.keyId) << "): " << e.reason
                                  << (e.repeats > 1 ? " (" + std::to_string(e.repeats) + " times)" : "");
  }
}

void ZapHandler::run() {
  std::vector<std::string> req;
  while (!stop_) {
    if (!recvParts(socket_, &req)) continue;  // timeout: look at stop_
    // version, request id, domain, address, routing id, mechanism, credentials...
    if (req.size() < 6) {
      sendParts(socket_, {"1.0", req.size() > 1 ? req[1] : "", "500", "malformed ZAP request", "", ""});
      continue;
    }
    ZapEvent refusal;
    refusal.domain = req[2];
    refusal.address = req[3];
    refusal.mechanism = req[5];
    const std::string rawKey = req.size() > 6 ? req[6] : "";
    if (refusal.mechanism == "CURVE") refusal.publicKey = z85(rawKey);
    std::string userId;
    if (req[0] == "1.0" && decide(refusal.domain, refusal.mechanism, refusal.publicKey, &userId, &refusal)) {
      ++admitted_;
      sendParts(socket_, {"1.0", req[1], "200", "OK", userId, ""});
    } else {
      if (req[0] != "1.0") refusal.reason = "ZAP version " + req[0];
      sendParts(socket_, {"1.0", req[1], "400", refusal.reason, "", ""});
      record(std::move(refusal));
    }
  }
}

}  // namespace paonav
