#include "page_guard.h"

#include <arpa/inet.h>
#include <sys/random.h>

#include <algorithm>
#include <cctype>
#include <cerrno>

namespace paonav::web {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// The name of a Host header without its port: "[::1]:8080" -> "::1",
// "127.0.0.1:8080" -> "127.0.0.1", "Display:80" -> "display".
std::string hostName(std::string_view host) {
  if (!host.empty() && host.front() == '[') {
    const auto close = host.find(']');
    return close == std::string_view::npos ? std::string() : lower(host.substr(1, close - 1));
  }
  const auto colon = host.rfind(':');
  return lower(colon == std::string_view::npos ? host : host.substr(0, colon));
}

bool ipLiteral(const std::string& name) {
  unsigned char buf[16];
  return ::inet_pton(AF_INET, name.c_str(), buf) == 1 || ::inet_pton(AF_INET6, name.c_str(), buf) == 1;
}

// The same length and bytes, without stopping at the first difference.
bool sameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string queryValue(std::string_view query, std::string_view key) {
  size_t at = 0;
  while (at <= query.size()) {
    const auto end = std::min(query.find('&', at), query.size());
    const std::string_view part = query.substr(at, end - at);
    if (part.size() > key.size() && part.substr(0, key.size()) == key && part[key.size()] == '=')
      return std::string(part.substr(key.size() + 1));
    at = end + 1;
  }
  return {};
}

Result<std::string> randomToken() {
  unsigned char raw[16];
  size_t got = 0;
  while (got < sizeof raw) {
    const ssize_t n = ::getrandom(raw + got, sizeof raw - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errnoError(ErrorCode::kUnavailable, "getrandom: cannot make the page's session token");
    }
    got += static_cast<size_t>(n);
  }
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : raw) {
    out.push_back(kHex[c >> 4]);
    out.push_back(kHex[c & 0xf]);
  }
  return out;
}

}  // namespace

Result<PageGuard> PageGuard::create(std::vector<std::string> allowedHosts) {
  PageGuard g;
  PAONAV_ASSIGN_OR_RETURN(g.token_, randomToken());
  for (auto& h : allowedHosts) g.allowedHosts_.push_back(lower(h));
  return g;
}

std::string PageGuard::checkHost(const char* host) const {
  if (host == nullptr || *host == '\0') return "no Host header";
  const std::string name = hostName(host);
  if (name == "localhost" || ipLiteral(name)) return {};
  if (std::find(allowedHosts_.begin(), allowedHosts_.end(), name) != allowedHosts_.end()) return {};
  return "Host \"" + std::string(host).substr(0, 100) +
         "\" is not an IP address, localhost or a name in [http] allowed_hosts (DNS rebinding?)";
}

std::string PageGuard::checkOrigin(const char* host, const char* origin) const {
  const std::string o = lower(origin);
  const std::string h = lower(host);
  if (o == "http://" + h || o == "https://" + h) return {};
  return "Origin \"" + std::string(origin).substr(0, 100) + "\" is not this page's (http://" +
         std::string(host).substr(0, 100) + "): another site's page";
}

std::string PageGuard::checkSession(const char* host, const char* origin) const {
  if (auto why = checkHost(host); !why.empty()) return why;
  if (origin != nullptr && *origin != '\0') return checkOrigin(host, origin);
  return {};
}

std::string PageGuard::checkWebSocket(const char* host, const char* origin, const char* query) const {
  if (auto why = checkHost(host); !why.empty()) return why;
  if (origin == nullptr || *origin == '\0') return "no Origin header (only the page opens /ws)";
  if (auto why = checkOrigin(host, origin); !why.empty()) return why;
  if (!sameSecret(queryValue(query ? query : "", "token"), token_))
    return "no valid session token (the page gets it from GET /session)";
  return {};
}

std::string PageGuard::sessionJson() const {
  return "{\"token\":\"" + token_ + "\"}";
}

}  // namespace paonav::web
