#pragma once
// What libzmq knows about a socket's connections and does not say through
// send/receive: a CURVE handshake that failed (a rogue server holding another
// key on a device's port, a device that refuses our key, a plaintext peer), a
// handshake that succeeded, a peer that dropped. A failed handshake on a
// client socket never reaches the ZAP handler (that runs on the server), so
// without this it is invisible at the host: the link just stays silent.
//
// zmq_socket_monitor publishes the events on an inproc PAIR; SocketMonitor
// owns the reading end and is drained non-blocking (no thread of its own)
// from the thread that owns the monitored socket. It must be destroyed before
// the monitored socket (it stops the monitor on it): declare it after.
// Events before attach() are lost, and libzmq gives up on a peer for good
// after some protocol errors (a mechanism mismatch): attach, then connect (or
// reconnect a socket that connected already).

#include <zmq.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "paonav/common/result.h"

namespace paonav {

struct SocketEvent {
  enum class Kind {
    kConnected,           // TCP connected (the handshake follows)
    kHandshakeSucceeded,  // the security handshake completed: messages may flow
    kHandshakeFailed,     // the peer hung up during the handshake (ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL)
    kProtocolError,       // ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL; value: ZMQ_PROTOCOL_ERROR_*
    kAuthRefused,         // ZMQ_EVENT_HANDSHAKE_FAILED_AUTH; value: the ZAP status code (400, ...)
    kDisconnected,        // an established (or half-made) connection closed
  };
  Kind kind = Kind::kConnected;
  uint32_t value = 0;     // errno, protocol error code or ZAP status, per kind
  std::string endpoint;   // the peer's address as libzmq reports it
  bool handshakeFailure() const {
    return kind == Kind::kHandshakeFailed || kind == Kind::kProtocolError || kind == Kind::kAuthRefused;
  }
  // In words, for the log, the audit log and a link's reason. `client`: the
  // monitored socket connects out with a pinned server key (a device link);
  // otherwise it is a server and the peer is one of its clients.
  std::string describe(bool client) const;
  const char* kindName() const;  // "handshake_failed", "protocol_error", ...
};

class SocketMonitor {
 public:
  // Starts monitoring `socket` (call from the thread that owns it). The
  // events watched: connected, disconnected, handshake succeeded and failed.
  static Result<SocketMonitor> attach(zmq::socket_t& socket);
  ~SocketMonitor();
  SocketMonitor(SocketMonitor&& other) noexcept;
  SocketMonitor& operator=(SocketMonitor&&) = delete;
  SocketMonitor(const SocketMonitor&) = delete;
  SocketMonitor& operator=(const SocketMonitor&) = delete;

  // Every event queued so far; never blocks. A malformed event is skipped.
  std::vector<SocketEvent> drain();

 private:
  SocketMonitor(void* target, zmq::socket_t pair) : target_(target), pair_(std::move(pair)) {}
  void* target_ = nullptr;  // the monitored socket's handle (stable across moves of its owner)
  zmq::socket_t pair_;
};

}  // namespace paonav
