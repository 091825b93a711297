#pragma once
// The process's ZAP handler (ZeroMQ RFC 27) on inproc://zeromq.zap.01 of
// sharedContext(): libzmq asks it about every CURVE client that completes a
// handshake with a server socket of this process, before any message passes.
// Each server socket names a ZAP domain (SocketOptions::zapDomain); a domain
// admits the keys of an allow-list whose role is one of the domain's roles.
// An unknown domain, an unknown key or a key of another role is refused
// (status 400): the client is disconnected and never sees or sends a message.
// Admitted clients get their allow-list id as ZAP User-Id, which REP sockets
// report as the "User-Id" property of each request (Replier::lastPeer()).
//
// Refusals are logged (at most once per domain, key and address every 10 s,
// with a repeat count) and queued for takeEvents(), so paonavd can route
// them into its audit log from its own thread. The repeat counts live in a
// table of at most kMaxTrackedRefusers entries: anyone can offer a new key
// per handshake, and the least recently refused entry is forgotten first
// (its next refusal is then reported at once, never hidden).

#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "paonav/common/bounded_table.h"
#include "paonav/common/curve_keys.h"
#include "paonav/common/result.h"

namespace paonav {

struct ZapEvent {
  std::string domain;     // the server socket's ZAP domain ("nav", "command", "data", ...)
  std::string address;    // the client's IP address as libzmq reports it
  std::string mechanism;  // "CURVE" (or "NULL"/"PLAIN" on a misconfigured socket)
  std::string publicKey;  // the client's key, Z85 (empty for non-CURVE)
  std::string keyId;      // allow-list id when the key is known (wrong role), else empty
  std::string reason;     // why it was refused
  uint64_t repeats = 1;   // refusals of this domain and key folded into this event
};

class ZapHandler {
 public:
  // The handler of sharedContext(), bound and running after the first call.
  static Result<ZapHandler*> instance();
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;

  // Admits, on sockets of this domain, the keys whose role is in `roles`
  // (replaces an earlier definition of the domain).
  void setDomain(const std::string& domain, const std::vector<AllowedKey>& keys, const std::vector<KeyRole>& roles);
  // Refusals since the last call, oldest first (at most 256 kept).
  std::vector<ZapEvent> takeEvents();
  uint64_t refused() const { return refused_.load(); }
  uint64_t admitted() const { return admitted_.load(); }
  static constexpr size_t kMaxTrackedRefusers = 1024;
  size_t trackedRefusers() const;
  // false: refusals are only queued, the caller logs them (paonavd).
  void setLogRefusals(bool log) { log_ = log; }

 private:
  ZapHandler() = default;
  Status start();
  void run();
  // Decides one request; fills user id or the refusal.
  bool decide(const std::string& domain, const std::string& mechanism, const std::string& key, std::string* userId,
              ZapEvent* refusal);
  void record(ZapEvent e);

  struct Domain {
    std::map<std::string, AllowedKey> keys;  // by Z85 public key
    std::vector<KeyRole> roles;
  };
  mutable std::mutex mutex_;
  std::map<std::string, Domain> domains_;
  std::deque<ZapEvent> events_;
  struct LastLogged {
    int64_t ms = 0;
    uint64_t suppressed = 0;
  };
  BoundedTable<LastLogged> lastLogged_{kMaxTrackedRefusers};  // domain|key|address
  std::atomic<uint64_t> refused_{0}, admitted_{0};
  std::atomic<bool> log_{true};
  std::atomic<bool> stop_{false};
  void* socket_ = nullptr;  // REP on inproc://zeromq.zap.01, used by the thread only after start()
  std::thread thread_;
};

}  // namespace paonav
