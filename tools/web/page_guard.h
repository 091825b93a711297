#pragma once
// Who may reach the page and its command WebSocket. paonav-web commands
// paonavd with a command-role key, so whatever reaches /ws can set the
// target or restart the workflow. A browser lets any page open a WebSocket
// to any address (the same-origin policy does not cover WebSockets), and DNS
// rebinding lets a remote page talk to 127.0.0.1 under its own name. Three
// checks stop both:
//  - Host: an IP literal, "localhost" or a name listed in [http]
//    allowed_hosts, for every request (a rebound name is refused at once);
//  - Origin on /ws: present and the page's own (scheme://Host);
//  - a session token, random per gateway run, served to the page by
//    GET /session and required on /ws?token=...: a page of another origin
//    cannot read that response (no CORS headers), so it cannot open /ws.
// Not stopped: a process on this machine (or, when bound off loopback, any
// machine that can reach the port) can load the page like a browser does.
#include <string>
#include <string_view>
#include <vector>

#include "paonav/common/result.h"

namespace paonav::web {

class PageGuard {
 public:
  // allowedHosts: host names beyond IP literals and localhost (no port).
  // Errors: kUnavailable when no random token can be made (getrandom).
  static Result<PageGuard> create(std::vector<std::string> allowedHosts);

  // Empty when allowed, else why not (for the log and the 4xx body).
  std::string checkHost(const char* host) const;
  // GET /session: Host as above; an Origin, when a browser sends one, must
  // be the page's own.
  std::string checkSession(const char* host, const char* origin) const;
  // The WebSocket upgrade on /ws: Host, Origin and ?token=.
  std::string checkWebSocket(const char* host, const char* origin, const char* query) const;

  const std::string& token() const { return token_; }
  // {"token":"..."}: the body of GET /session.
  std::string sessionJson() const;

 private:
  PageGuard() = default;
  std::string checkOrigin(const char* host, const char* origin) const;

  std::vector<std::string> allowedHosts_;
  std::string token_;
};

}  // namespace paonav::web
