#pragma once
// The HTTP and WebSocket side of paonav-web, on civetweb: serves the page's
// files from one directory and keeps the WebSocket clients at /ws.
//
// Every client has its own sender thread and three slots: the newest nav
// message, the newest image and a short queue of command replies. A new nav
// state or image replaces the one not yet sent, so a slow browser sees
// fewer updates, never old ones, and never holds up the others.
//
// Every request passes a PageGuard: Host on all of them, Origin and the
// session token (GET /session) on the WebSocket upgrade.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "paonav/common/result.h"

struct mg_context;
struct mg_connection;

namespace paonav::web {

struct ServerOptions {
  std::string listen = "127.0.0.1:8080";  // civetweb listening_ports
  std::string wwwDir;
  int threads = 8;  // civetweb worker threads (one per open connection)
  // Host names the page may be loaded under besides IP literals and
  // localhost ([http] allowed_hosts; see page_guard.h).
  std::vector<std::string> allowedHosts;
};

class WebServer {
 public:
  // Text message from a page; returns the reply to send it (empty: none).
  using RequestHandler = std::function<std::string(const std::string&)>;

  // Errors: kUnavailable when the port cannot be bound (names it) or no
  // session token can be made.
  static Result<std::unique_ptr<WebServer>> start(const ServerOptions& options, RequestHandler onRequest);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  int port() const { return port_; }  // the bound port
  std::string url() const;            // http://HOST:PORT/

  // To every client; nav and image replace what is not yet sent.
  void pushNav(std::string json);
  void pushImage(std::shared_ptr<const std::string> binary);
  void pushText(const std::string& json);  // queued (gateway status, events)
  size_t clients() const;

  struct Impl;

 private:
  WebServer() = default;
  std::unique_ptr<Impl> impl_;
  mg_context* ctx_ = nullptr;
  int port_ = 0;
  std::string host_;
};

}  // namespace paonav::web
