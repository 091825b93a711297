#include "page_client.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>

namespace paonav::latency {
namespace {

Status sendAll(int fd, const std::string& data) {
  size_t off = 0;
  while (off < data.size()) {
    const ssize_t n = ::send(fd, data.data() + off, data.size() - off, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Error(ErrorCode::kIo, std::string("WebSocket send: ") + std::strerror(errno));
    off += static_cast<size_t>(n);
  }
  return okStatus();
}

Result<int> connectLoopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Error(ErrorCode::kIo, std::string("socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd);
    return Error(ErrorCode::kUnavailable, "paonav-web on port " + std::to_string(port) + ": " + std::strerror(e));
  }
  return fd;
}

// Sends one request and reads until the end of the response head (and,
// with a Content-Length, the whole body). Returns everything read.
Result<std::string> exchange(int fd, const std::string& request, const char* what) {
  PAONAV_TRY(sendAll(fd, request));
  std::string got;
  char chunk[4096];
  auto complete = [&got] {
    const size_t end = got.find("\r\n\r\n");
    if (end == std::string::npos) return false;
    const size_t cl = got.find("Content-Length: ");
    if (cl == std::string::npos || cl > end) return true;
    return got.size() >= end + 4 + std::stoul(got.substr(cl + 16));
  };
  while (!complete()) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 3000) <= 0) return Error(ErrorCode::kTimeout, std::string("paonav-web did not answer ") + what);
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n <= 0) return Error(ErrorCode::kIo, std::string("paonav-web closed the connection during ") + what);
    got.append(chunk, static_cast<size_t>(n));
  }
  return got;
}

// The page's first step: GET /session for the token /ws requires
// (tools/web/page_guard.h), as the page's own script does.
Result<std::string> sessionToken(int port, const std::string& host) {
  PAONAV_ASSIGN_OR_RETURN(const int fd, connectLoopback(port));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  PAONAV_ASSIGN_OR_RETURN(const std::string answer,
                          exchange(fd, "GET /session HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n",
                                   "GET /session"));
  if (answer.compare(0, 12, "HTTP/1.1 200") != 0)
    return Error(ErrorCode::kCorrupt, "GET /session refused: " + answer.substr(0, answer.find("\r\n")));
  const std::string key = "\"token\":\"";
  const size_t at = answer.find(key);
  const size_t end = at == std::string::npos ? at : answer.find('"', at + key.size());
  if (end == std::string::npos) return Error(ErrorCode::kCorrupt, "GET /session: no token in the answer");
  return answer.substr(at + key.size(), end - at - key.size());
}

}  // namespace

Result<std::unique_ptr<PageClient>> PageClient::connect(int port) {
  const std::string host = "127.0.0.1:" + std::to_string(port);
  PAONAV_ASSIGN_OR_RETURN(const std::string token, sessionToken(port, host));
  PAONAV_ASSIGN_OR_RETURN(const int fd, connectLoopback(port));
  std::unique_ptr<PageClient> c(new PageClient(fd));
  // Any 16-byte key, base64: the client checks nothing of the answer but 101.
  // Host, Origin and token as a browser showing the page sends them.
  const std::string request = "GET /ws?token=" + token + " HTTP/1.1\r\nHost: " + host + "\r\nOrigin: http://" + host +
                              "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                              "Sec-WebSocket-Key: cGFvbmF2LWxhdGVuY3kxIQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
  PAONAV_ASSIGN_OR_RETURN(const std::string head, exchange(fd, request, "the WebSocket upgrade"));
  if (head.compare(0, 12, "HTTP/1.1 101") != 0)
    return Error(ErrorCode::kCorrupt, "WebSocket upgrade refused: " + head.substr(0, head.find("\r\n")));
  c->buf_ = head.substr(head.find("\r\n\r\n") + 4);
  c->thread_ = std::thread([p = c.get()] { p->readLoop(); });
  return c;
}

PageClient::~PageClient() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) ::close(fd_);
}

void PageClient::readLoop() {
  char chunk[65536];
  while (!stop_) {
    parseFrames();
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) return;  // closed: the counters stop growing, which the report shows
    bytes_ += static_cast<uint64_t>(n);
    buf_.append(chunk, static_cast<size_t>(n));
  }
}

void PageClient::parseFrames() {
  for (;;) {
    if (buf_.size() < 2) return;
    const auto b0 = static_cast<uint8_t>(buf_[0]), b1 = static_cast<uint8_t>(buf_[1]);
    size_t header = 2;
    uint64_t len = b1 & 0x7f;
    if (len == 126) {
      if (buf_.size() < 4) return;
      len = (static_cast<uint64_t>(static_cast<uint8_t>(buf_[2])) << 8) | static_cast<uint8_t>(buf_[3]);
      header = 4;
    } else if (len == 127) {
      if (buf_.size() < 10) return;
      len = 0;
      for (size_t i = 2; i < 10; ++i) len = (len << 8) | static_cast<uint8_t>(buf_[i]);
      header = 10;
    }
    if (b1 & 0x80) header += 4;  // servers never mask; tolerated anyway
    if (buf_.size() < header + len) return;
    const int opcode = b0 & 0x0f;
    if (opcode == 0x1) ++text_;
    if (opcode == 0x2) ++binary_;
    if (opcode == 0x9) sendPong(buf_.substr(header, len));
    buf_.erase(0, header + len);
  }
}

void PageClient::sendPong(const std::string& payload) {
  // Client frames are masked (RFC 6455 5.3); a zero mask keeps the payload.
  std::string f;
  f.push_back(static_cast<char>(0x8a));
  f.push_back(static_cast<char>(0x80 | (payload.size() & 0x7f)));
  f.append(4, '\0');
  f += payload.substr(0, 125);
  (void)sendAll(fd_, f);
}

}  // namespace paonav::latency
