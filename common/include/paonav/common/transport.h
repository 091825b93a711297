#pragma once
// ZeroMQ transport (DESIGN §4): PUB/SUB with the topic as the first frame and
// the serialized protobuf second; REQ/REP for commands and device control.
// Sockets are RAII objects; every call returns a Result and never throws.

#include <zmq.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "paonav/common/result.h"

namespace google::protobuf {
class MessageLite;
}

namespace paonav {

// CURVE keys, Z85 text (40 characters each), as written by zmq_curve_keypair.
struct CurveKeys {
  std::string publicKey;
  std::string secretKey;
  std::string serverKey;  // clients only: the server's public key
};

struct SocketOptions {
  int sendHwm = 1000;       // messages queued per peer before dropping (PUB) / blocking
  int recvHwm = 1000;
  int lingerMs = 0;         // never block shutdown on unsent messages
  int64_t maxMessageBytes = 32 << 20;  // larger inbound messages drop the peer (ZMQ_MAXMSGSIZE)
  bool conflate = false;    // keep only the newest message (single-part only; unused for PUB/SUB)
  std::optional<CurveKeys> curve;  // set: encrypt (server role for bind, client for connect)
  // CURVE servers: the ZAP domain whose allow-list admits clients (see
  // zap_handler.h). Empty on a CURVE server: every client that knows the
  // server key is admitted (no ZAP handler asked), which no program does.
  std::string zapDomain;
};

// Who sent the last request on a Replier, as libzmq's message properties say.
struct PeerInfo {
  std::string userId;   // ZAP User-Id: the allow-list id of the client's key (empty: plaintext)
  std::string address;  // "Peer-Address": the client's IP address
};

// Options tuned for video: a tiny queue so the newest frame wins.
SocketOptions videoSocketOptions();

struct Message {
  std::string topic;
  std::string payload;
};

// Is CURVE available in this libzmq build?
bool curveSupported();
// Generates a CURVE key pair (Z85).
Result<CurveKeys> generateCurveKeys();

zmq::context_t& sharedContext();

class Publisher {
 public:
  // Binds, e.g. "tcp://*:5551" or "tcp://127.0.0.1:*" (ephemeral port).
  static Result<Publisher> bind(const std::string& endpoint, const SocketOptions& options = {});
  // The endpoint actually bound (with the chosen port for "*").
  const std::string& endpoint() const { return endpoint_; }
  // Never blocks: a message the high-water mark refuses is dropped and counted.
  Status publish(std::string_view topic, std::string_view payload);
  Status publish(std::string_view topic, const google::protobuf::MessageLite& message);
  uint64_t published() const { return published_; }
  uint64_t dropped() const { return dropped_; }
  bool encrypted() const { return encrypted_; }
  zmq::socket_t& socket() { return socket_; }  // for a SocketMonitor

 private:
  explicit Publisher(zmq::socket_t s) : socket_(std::move(s)) {}
  zmq::socket_t socket_;
  bool encrypted_ = false;
  std::string endpoint_;
  uint64_t published_ = 0;
  uint64_t dropped_ = 0;
};

class Subscriber {
 public:
  // Connects to each endpoint and subscribes to each topic (empty list: all).
  static Result<Subscriber> connect(const std::vector<std::string>& endpoints,
                                    const std::vector<std::string>& topics,
                                    const SocketOptions& options = {});
  // Waits up to timeoutMs (0: poll, -1: forever). nullopt on timeout or
  // interruption by a signal. A message that is not exactly [topic, payload]
  // is discarded, counted in malformed() and reported as an error.
  Result<std::optional<Message>> receive(int timeoutMs);
  uint64_t malformed() const { return malformed_; }
  // Drops and re-establishes every connection. libzmq gives up on a peer
  // for good after a protocol error (e.g. a message over maxMessageBytes),
  // even when a new publisher binds the endpoint; a link that stays silent
  // is healed by calling this.
  Status reconnect();
  uint64_t reconnects() const { return reconnects_; }
  zmq::socket_t& socket() { return socket_; }
  bool encrypted() const { return encrypted_; }

 private:
  explicit Subscriber(zmq::socket_t s) : socket_(std::move(s)) {}
  zmq::socket_t socket_;
  bool encrypted_ = false;
  std::vector<std::string> endpoints_;
  uint64_t malformed_ = 0;
  uint64_t reconnects_ = 0;
};

class Replier {
 public:
  static Result<Replier> bind(const std::string& endpoint, const SocketOptions& options = {});
  const std::string& endpoint() const { return endpoint_; }
  // One request, or nullopt on timeout. After a request, reply() must follow.
  Result<std::optional<std::string>> receive(int timeoutMs);
  Status reply(std::string_view payload);
  zmq::socket_t& socket() { return socket_; }
  // The sender of the request receive() returned last.
  const PeerInfo& lastPeer() const { return lastPeer_; }
  bool encrypted() const { return encrypted_; }

 private:
  explicit Replier(zmq::socket_t s) : socket_(std::move(s)) {}
  zmq::socket_t socket_;
  PeerInfo lastPeer_;
  bool encrypted_ = false;
  std::string endpoint_;
};

class Requester {
 public:
  static Result<Requester> connect(const std::string& endpoint, const SocketOptions& options = {});
  // Sends and waits up to timeoutMs for the reply; kTimeout if none came.
  // The socket stays usable after a timeout (REQ_RELAXED + REQ_CORRELATE).
  Result<std::string> request(std::string_view payload, int timeoutMs);
  bool encrypted() const { return encrypted_; }
  zmq::socket_t& socket() { return socket_; }  // for a SocketMonitor
  // Drops and re-establishes the connection (as Subscriber::reconnect).
  Status reconnect();

 private:
  explicit Requester(zmq::socket_t s) : socket_(std::move(s)) {}
  zmq::socket_t socket_;
  std::string endpoint_;
  bool encrypted_ = false;
};

// Waits until any of the sockets is readable; returns the indices that are.
Result<std::vector<size_t>> pollReadable(const std::vector<zmq::socket_t*>& sockets, int timeoutMs);

}  // namespace paonav
