#include "web_server.h"

#include <civetweb.h>

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "page_guard.h"
#include "paonav/common/log.h"

namespace paonav::web {

namespace {

// Replies and status messages waiting for one client beyond this are dropped
// (oldest first): a browser that stopped reading must not grow the gateway.
constexpr size_t kMaxQueuedText = 64;

struct Client {
  mg_connection* conn = nullptr;
  std::mutex m;
  std::condition_variable cv;
  std::string nav;
  std::shared_ptr<const std::string> image;
  std::deque<std::string> text;
  bool closing = false;
  std::thread sender;

  void run() {
    for (;;) {
      std::string navOut;
      std::shared_ptr<const std::string> imageOut;
      std::deque<std::string> textOut;
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return closing || !nav.empty() || image || !text.empty(); });
        if (closing) return;
        navOut.swap(nav);
        imageOut.swap(image);
        textOut.swap(text);
      }
      bool ok = true;
      for (const auto& t : textOut)
        ok = ok && mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_TEXT, t.data(), t.size()) > 0;
      if (ok && !navOut.empty())
        ok = mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_TEXT, navOut.data(), navOut.size()) > 0;
      if (ok && imageOut)
        ok = mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_BINARY, imageOut->data(), imageOut->size()) > 0;
      if (!ok) {
        std::lock_guard<std::mutex> lock(m);
        closing = true;  // civetweb closes the connection and calls onClose
        return;
      }
    }
  }
};

// Requests beyond this wait for no one: the page gets a BUSY refusal.
constexpr size_t kMaxPendingRequests = 32;

void queueText(Client& c, std::string text) {
  {
    std::lock_guard<std::mutex> lock(c.m);
    c.text.push_back(std::move(text));
    while (c.text.size() > kMaxQueuedText) c.text.pop_front();
  }
  c.cv.notify_one();
}

}  // namespace

struct WebServer::Impl {
  explicit Impl(PageGuard g) : guard(std::move(g)) {}
  PageGuard guard;
  RequestHandler onRequest;
  mutable std::mutex m;
  std::map<const mg_connection*, std::shared_ptr<Client>> clients;

  // Page requests run here, one at a time, never on civetweb's connection
  // thread: civetweb holds the connection while its data handler runs, so a
  // slow paonavd would hold up everything sent to that page.
  std::mutex qm;
  std::condition_variable qcv;
  std::deque<std::pair<std::weak_ptr<Client>, std::string>> requests;
  bool stopping = false;
  std::thread worker;

  void work() {
    for (;;) {
      std::pair<std::weak_ptr<Client>, std::string> job;
      {
        std::unique_lock<std::mutex> lock(qm);
        qcv.wait(lock, [&] { return stopping || !requests.empty(); });
        if (stopping) return;
        job = std::move(requests.front());
        requests.pop_front();
      }
      std::string reply = onRequest(job.second);
      if (auto c = job.first.lock(); c && !reply.empty()) queueText(*c, std::move(reply));
    }
  }

  template <typename F>
  void each(F f) {
    std::lock_guard<std::mutex> lock(m);
    for (auto& [conn, c] : clients) {
      {
        std::lock_guard<std::mutex> cl(c->m);
        f(*c);
      }
      c->cv.notify_one();
    }
  }
};

namespace {

// Every request, before civetweb serves a file or upgrades /ws: a Host that
// is not ours (DNS rebinding) gets 421 and nothing else.
int onBeginRequest(mg_connection* conn) {
  auto* impl = static_cast<WebServer::Impl*>(mg_get_user_data(mg_get_context(conn)));
  const std::string why = impl->guard.checkHost(mg_get_header(conn, "Host"));
  if (why.empty()) return 0;  // 0: civetweb goes on
  PAONAV_LOG(kWarn, "web") << "refused a request: " << why;
  mg_send_http_error(conn, 421, "%s", why.c_str());
  return 421;
}

int onSession(mg_connection* conn, void* data) {
  auto* impl = static_cast<WebServer::Impl*>(data);
  const std::string why = impl->guard.checkSession(mg_get_header(conn, "Host"), mg_get_header(conn, "Origin"));
  if (!why.empty()) {
    PAONAV_LOG(kWarn, "web") << "refused GET /session: " << why;
    mg_send_http_error(conn, 403, "%s", why.c_str());
    return 403;
  }
  const std::string body = impl->guard.sessionJson();
  mg_printf(conn,
            "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nCache-Control: no-store\r\n"
            "Content-Length: %zu\r\nConnection: close\r\n\r\n",
            body.size());
  mg_write(conn, body.data(), body.size());
  return 200;
}

int onConnect(const mg_connection* conn, void* data) {
  auto* impl = static_cast<WebServer::Impl*>(data);
  const mg_request_info* ri = mg_get_request_info(conn);
  const std::string why = impl->guard.checkWebSocket(mg_get_header(conn, "Host"), mg_get_header(conn, "Origin"),
                                                     ri ? ri->query_string : nullptr);
  if (why.empty()) return 0;  // 0: accept
  PAONAV_LOG(kWarn, "web") << "refused a WebSocket on /ws from " << (ri ? ri->remote_addr : "?") << ": " << why;
  return 1;  // civetweb closes the connection: no command is relayed
}

void onReady(mg_connection* conn, void* data) {
  auto* impl = static_cast<WebServer::Impl*>(data);
  auto c = std::make_shared<Client>();
  c->conn = conn;
  Client* raw = c.get();
  c->sender = std::thread([raw] { raw->run(); });
  std::lock_guard<std::mutex> lock(impl->m);
  impl->clients[conn] = c;
  PAONAV_LOG(kInfo, "web") << "page connected (" << impl->clients.size() << " open)";
}

int onData(mg_connection* conn, int bits, char* data, size_t len, void* cbdata) {
  auto* impl = static_cast<WebServer::Impl*>(cbdata);
  const int opcode = bits & 0x0f;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
  if (opcode != MG_WEBSOCKET_OPCODE_TEXT) return 1;  // pings and binary: nothing to do
  std::shared_ptr<Client> c;
  {
    std::lock_guard<std::mutex> lock(impl->m);
    auto it = impl->clients.find(conn);
    if (it == impl->clients.end()) return 1;
    c = it->second;
  }
  bool queued = false;
  {
    std::lock_guard<std::mutex> lock(impl->qm);
    if (impl->requests.size() < kMaxPendingRequests) {
      impl->requests.emplace_back(c, std::string(data, len));
      queued = true;
    }
  }
  if (queued)
    impl->qcv.notify_one();
  else
    queueText(
        *c,
        R"({"type":"reply","id":0,"code":"GATEWAY_BUSY","ok":false,"message":"too many requests waiting for paonavd","argument":"","detail":null,"detail_kind":""})");
  return 1;
}

void onClose(const mg_connection* conn, void* cbdata) {
  auto* impl = static_cast<WebServer::Impl*>(cbdata);
  std::shared_ptr<Client> c;
  {
    std::lock_guard<std::mutex> lock(impl->m);
    auto it = impl->clients.find(conn);
    if (it == impl->clients.end()) return;
    c = std::move(it->second);
    impl->clients.erase(it);
  }
  {
    std::lock_guard<std::mutex> lock(c->m);
    c->closing = true;
  }
  c->cv.notify_one();
  if (c->sender.joinable()) c->sender.join();
  c->conn = nullptr;
  PAONAV_LOG(kInfo, "web") << "page disconnected";
}

}  // namespace

Result<std::unique_ptr<WebServer>> WebServer::start(const ServerOptions& options, RequestHandler onRequest) {
  auto guard = PageGuard::create(options.allowedHosts);
  if (!guard.ok()) return guard.error();
  std::unique_ptr<WebServer> s(new WebServer);
  s->impl_ = std::make_unique<Impl>(std::move(guard).value());
  s->impl_->onRequest = std::move(onRequest);
  Impl* impl = s->impl_.get();
  s->impl_->worker = std::thread([impl] { impl->work(); });
  const std::string threads = std::to_string(options.threads);
  const char* opts[] = {"listening_ports", options.listen.c_str(), "document_root", options.wwwDir.c_str(),
                        "num_threads", threads.c_str(), "enable_directory_listing", "no",
                        "websocket_timeout_ms", "3600000",
                        // The page is live data: a browser must never show a cached copy.
                        "static_file_max_age", "0", nullptr};
  mg_callbacks cb{};
  cb.log_message = [](const mg_connection*, const char* message) {
    PAONAV_LOG(kWarn, "http") << message;
    return 1;
  };
  cb.begin_request = onBeginRequest;
  mg_init_library(0);
  s->ctx_ = mg_start(&cb, impl, opts);
  if (!s->ctx_)
    return Error(ErrorCode::kUnavailable,
                 "cannot listen on " + options.listen + " (port in use, or not an address of this machine?)");
  mg_set_request_handler(s->ctx_, "/session$", onSession, impl);
  mg_set_websocket_handler(s->ctx_, "/ws", onConnect, onReady, onData, onClose, impl);
  mg_server_port ports[4];
  const int n = mg_get_server_ports(s->ctx_, 4, ports);
  s->port_ = n > 0 ? ports[0].port : 0;
  const std::string& l = options.listen;
  const auto colon = l.rfind(':');
  s->host_ = colon == std::string::npos ? "127.0.0.1" : l.substr(0, colon);
  if (s->host_.empty() || s->host_ == "0.0.0.0") s->host_ = "127.0.0.1";
  return s;
}

WebServer::~WebServer() {
  if (ctx_) mg_stop(ctx_);  // closes every connection: onClose joins their senders
  {
    std::lock_guard<std::mutex> lock(impl_->qm);
    impl_->stopping = true;
  }
  impl_->qcv.notify_one();
  if (impl_->worker.joinable()) impl_->worker.join();
}

std::string WebServer::url() const {
  return "http://" + host_ + ":" + std::to_string(port_) + "/";
}

void WebServer::pushNav(std::string json) {
  impl_->each([&](Client& c) { c.nav = json; });
}

void WebServer::pushImage(std::shared_ptr<const std::string> binary) {
  impl_->each([&](Client& c) { c.image = binary; });
}

void WebServer::pushText(const std::string& json) {
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->m);
    for (auto& [conn, c] : impl_->clients) all.push_back(c);
  }
  for (auto& c : all) queueText(*c, json);
}

size_t WebServer::clients() const {
  std::lock_guard<std::mutex> lock(impl_->m);
  return impl_->clients.size();
}

}  // namespace paonav::web
