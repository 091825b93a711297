#include "paonav/common/transport.h"

#include <google/protobuf/message_lite.h>

#include <algorithm>
#include <chrono>

namespace paonav {
namespace {

constexpr int kZapEnforceDomain = 93;  // ZMQ_ZAP_ENFORCE_DOMAIN

Error zmqError(const std::string& what, const zmq::error_t& e) {
  return Error(ErrorCode::kIo, what + ": " + e.what(), e.num());
}

Status applyOptions(zmq::socket_t& s, const SocketOptions& o, bool server) {
  try {
    s.set(zmq::sockopt::linger, o.lingerMs);
    s.set(zmq::sockopt::sndhwm, o.sendHwm);
    s.set(zmq::sockopt::rcvhwm, o.recvHwm);
    s.set(zmq::sockopt::maxmsgsize, o.maxMessageBytes);
    if (o.conflate) s.set(zmq::sockopt::conflate, 1);
    if (o.curve) {
      if (!curveSupported()) return Error(ErrorCode::kUnsupported, "this libzmq has no CURVE support");
      if (server) {
        // The domain first: ZAP must be in force before the socket accepts anyone.
        if (!o.zapDomain.empty()) s.set(zmq::sockopt::zap_domain, o.zapDomain);
        // Without this libzmq admits every CURVE client when no ZAP handler
        // answers (none bound, or its socket gone): refusal must not fail
        // open. ZMQ_ZAP_ENFORCE_DOMAIN is under ZMQ_BUILD_DRAFT_API in zmq.h
        // but implemented by libzmq >= 4.3.
        const int enforce = 1;
        if (zmq_setsockopt(s.handle(), kZapEnforceDomain, &enforce, sizeof enforce) != 0)
          return errnoError(ErrorCode::kUnsupported, "enforcing the ZAP domain (libzmq >= 4.3 needed)");
        s.set(zmq::sockopt::curve_server, 1);
        s.set(zmq::sockopt::curve_secretkey, o.curve->secretKey);
      } else {
        s.set(zmq::sockopt::curve_serverkey, o.curve->serverKey);
        s.set(zmq::sockopt::curve_publickey, o.curve->publicKey);
        s.set(zmq::sockopt::curve_secretkey, o.curve->secretKey);
      }
    }
  } catch (const zmq::error_t& e) {
    return zmqError("setting socket options", e);
  }
  return okStatus();
}

Result<zmq::socket_t> makeSocket(zmq::socket_type type, const SocketOptions& o, bool server) {
  try {
    zmq::socket_t s(sharedContext(), type);
    PAONAV_TRY(applyOptions(s, o, server));
    return s;
  } catch (const zmq::error_t& e) {
    return zmqError("creating socket", e);
  }
}

Result<std::string> bindSocket(zmq::socket_t& s, const std::string& endpoint) {
  try {
    s.bind(endpoint);
    return s.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    return Error(e.num() == EADDRINUSE ? ErrorCode::kUnavailable : ErrorCode::kInvalidArgument,
                 "cannot bind " + endpoint + ": " + e.what(), e.num());
  }
}

Status reconnectEndpoints(zmq::socket_t& s, const std::vector<std::string>& endpoints) {
  try {
    for (const auto& e : endpoints) {
      try {
        s.disconnect(e);
      } catch (const zmq::error_t&) {
        // ENOENT: the connection was already gone; connecting again is the point.
      }
      s.connect(e);
    }
  } catch (const zmq::error_t& e) {
    return zmqError("reconnect", e);
  }
  return okStatus();
}

// Receives one multipart message within timeoutMs; nullopt on timeout or
// EINTR. Loops because a readable socket may still yield nothing (a REQ
// socket with REQ_CORRELATE silently drops replies to earlier requests).
Result<std::optional<std::vector<zmq::message_t>>> recvMultipart(zmq::socket_t& s, int timeoutMs) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::milliseconds(std::max(0, timeoutMs));
  try {
    for (;;) {
      long waitMs = -1;
      if (timeoutMs >= 0)
        waitMs = std::max<long>(0, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
      zmq::pollitem_t item{s.handle(), 0, ZMQ_POLLIN, 0};
      const int n = zmq::poll(&item, 1, std::chrono::milliseconds(waitMs));
      if (n == 0) return std::optional<std::vector<zmq::message_t>>{};
      std::vector<zmq::message_t> parts;
      for (;;) {
        zmq::message_t m;
        if (!s.recv(m, zmq::recv_flags::dontwait)) break;
        const bool more = m.more();
        parts.push_back(std::move(m));
        if (!more) break;
      }
      if (!parts.empty()) return std::optional<std::vector<zmq::message_t>>(std::move(parts));
      if (timeoutMs >= 0 && Clock::now() >= deadline) return std::optional<std::vector<zmq::message_t>>{};
    }
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return std::optional<std::vector<zmq::message_t>>{};
    return zmqError("receive", e);
  }
}

}  // namespace

SocketOptions videoSocketOptions() {
  SocketOptions o;
  o.sendHwm = 2;
  o.recvHwm = 2;
  return o;
}

bool curveSupported() { return zmq_has("curve") == 1; }

Result<CurveKeys> generateCurveKeys() {
  if (!curveSupported()) return Error(ErrorCode::kUnsupported, "this libzmq has no CURVE support");
  char pub[41] = {0};
  char sec[41] = {0};
  if (zmq_curve_keypair(pub, sec) != 0) return errnoError(ErrorCode::kInternal, "zmq_curve_keypair failed");
  return CurveKeys{pub, sec, ""};
}

zmq::context_t& sharedContext() {
  static zmq::context_t ctx(1);
  return ctx;
}

Result<Publisher> Publisher::bind(const std::string& endpoint, const SocketOptions& options) {
  PAONAV_ASSIGN_OR_RETURN(zmq::socket_t s, makeSocket(zmq::socket_type::pub, options, true));
  Publisher p(std::move(s));
  p.encrypted_ = options.curve.has_value();
  PAONAV_ASSIGN_OR_RETURN(p.endpoint_, bindSocket(p.socket_, endpoint));
  return p;
}

Status Publisher::publish(std::string_view topic, std::string_view payload) {
  try {
    // PUB never blocks: at the high-water mark libzmq drops the message.
    auto r1 = socket_.send(zmq::buffer(topic), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    if (!r1) {
      ++dropped_;
      return okStatus();
    }
    auto r2 = socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait);
    if (!r2) {
      ++dropped_;
      return okStatus();
    }
    ++published_;
    return okStatus();
  } catch (const zmq::error_t& e) {
    return zmqError("publish on " + endpoint_, e);
  }
}

Status Publisher::publish(std::string_view topic, const google::protobuf::MessageLite& message) {
  std::string bytes;
  if (!message.SerializeToString(&bytes))
    return Error(ErrorCode::kInternal, "cannot serialize " + message.GetTypeName());
  return publish(topic, bytes);
}

Result<Subscriber> Subscriber::connect(const std::vector<std::string>& endpoints,
                                       const std::vector<std::string>& topics,
                                       const SocketOptions& options) {
  PAONAV_ASSIGN_OR_RETURN(zmq::socket_t s, makeSocket(zmq::socket_type::sub, options, false));
  Subscriber sub(std::move(s));
  sub.encrypted_ = options.curve.has_value();
  try {
    if (topics.empty()) sub.socket_.set(zmq::sockopt::subscribe, "");
    for (const auto& t : topics) sub.socket_.set(zmq::sockopt::subscribe, t);
    for (const auto& e : endpoints) sub.socket_.connect(e);
  } catch (const zmq::error_t& e) {
    return Error(ErrorCode::kInvalidArgument, std::string("cannot connect subscriber: ") + e.what(), e.num());
  }
  sub.endpoints_ = endpoints;
  return sub;
}

Status Subscriber::reconnect() {
  PAONAV_TRY(reconnectEndpoints(socket_, endpoints_));
  ++reconnects_;
  return okStatus();
}

Result<std::optional<Message>> Subscriber::receive(int timeoutMs) {
  PAONAV_ASSIGN_OR_RETURN(auto parts, recvMultipart(socket_, timeoutMs));
  if (!parts) return std::optional<Message>{};
  if (parts->size() != 2) {
    ++malformed_;
    return Error(ErrorCode::kCorrupt,
                 "message with " + std::to_string(parts->size()) + " frames (expected topic + payload)");
  }
  Message m{(*parts)[0].to_string(), (*parts)[1].to_string()};
  return std::optional<Message>(std::move(m));
}

Result<Replier> Replier::bind(const std::string& endpoint, const SocketOptions& options) {
  PAONAV_ASSIGN_OR_RETURN(zmq::socket_t s, makeSocket(zmq::socket_type::rep, options, true));
  Replier r(std::move(s));
  r.encrypted_ = options.curve.has_value();
  PAONAV_ASSIGN_OR_RETURN(r.endpoint_, bindSocket(r.socket_, endpoint));
  return r;
}

Result<std::optional<std::string>> Replier::receive(int timeoutMs) {
  PAONAV_ASSIGN_OR_RETURN(auto parts, recvMultipart(socket_, timeoutMs));
  if (!parts) return std::optional<std::string>{};
  // libzmq attaches the peer's properties to every frame; the ZAP handler
  // set User-Id, so it is the authenticated key, not something the peer says.
  lastPeer_ = {};
  if (!parts->empty()) {
    auto& first = parts->front();
    if (const char* u = zmq_msg_gets(first.handle(), "User-Id")) lastPeer_.userId = u;
    if (const char* a = zmq_msg_gets(first.handle(), "Peer-Address")) lastPeer_.address = a;
  }
  // A REP socket must answer every request; a multi-frame request is answered
  // by the caller with an error after seeing the concatenated payload fail to parse.
  std::string payload;
  for (auto& p : *parts) payload += p.to_string();
  return std::optional<std::string>(std::move(payload));
}

Status Replier::reply(std::string_view payload) {
  try {
    if (!socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait))
      return Error(ErrorCode::kUnavailable, "reply could not be sent");
    return okStatus();
  } catch (const zmq::error_t& e) {
    return zmqError("reply on " + endpoint_, e);
  }
}

Result<Requester> Requester::connect(const std::string& endpoint, const SocketOptions& options) {
  PAONAV_ASSIGN_OR_RETURN(zmq::socket_t s, makeSocket(zmq::socket_type::req, options, false));
  Requester r(std::move(s));
  r.encrypted_ = options.curve.has_value();
  try {
    r.socket_.set(zmq::sockopt::req_relaxed, 1);
    r.socket_.set(zmq::sockopt::req_correlate, 1);
    r.socket_.connect(endpoint);
  } catch (const zmq::error_t& e) {
    return Error(ErrorCode::kInvalidArgument, "cannot connect to " + endpoint + ": " + e.what(), e.num());
  }
  r.endpoint_ = endpoint;
  return r;
}

Status Requester::reconnect() { return reconnectEndpoints(socket_, {endpoint_}); }

Result<std::string> Requester::request(std::string_view payload, int timeoutMs) {
  try {
    if (!socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait))
      return Error(ErrorCode::kUnavailable, "request could not be queued (no peer)");
  } catch (const zmq::error_t& e) {
    return zmqError("request", e);
  }
  PAONAV_ASSIGN_OR_RETURN(auto parts, recvMultipart(socket_, timeoutMs));
  if (!parts) return Error(ErrorCode::kTimeout, "no reply within " + std::to_string(timeoutMs) + " ms");
  std::string out;
  for (auto& p : *parts) out += p.to_string();
  return out;
}

Result<std::vector<size_t>> pollReadable(const std::vector<zmq::socket_t*>& sockets, int timeoutMs) {
  std::vector<zmq::pollitem_t> items;
  items.reserve(sockets.size());
  for (auto* s : sockets) items.push_back({s->handle(), 0, ZMQ_POLLIN, 0});
  try {
    zmq::poll(items.data(), items.size(), std::chrono::milliseconds(timeoutMs));
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return std::vector<size_t>{};
    return zmqError("poll", e);
  }
  std::vector<size_t> ready;
  for (size_t i = 0; i < items.size(); ++i)
    if (items[i].revents & ZMQ_POLLIN) ready.push_back(i);
  return ready;
}

}  // namespace paonav
