// Adversarial review of issue 11: paonav-web holds a command-role key and
// relays whatever a WebSocket client sends to paonavd's command port. A
// browser lets any web page open a WebSocket to 127.0.0.1 (WebSockets are
// not bound by the same-origin policy; the server must check Origin), and
// DNS rebinding gives a remote page the same reach (the server must check
// Host). These probes speak raw WebSocket to the real WebServer and fail
// while such a client's command reaches the gateway's request handler.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "web_server.h"

namespace paonav::web {
namespace {

namespace fs = std::filesystem;

// A blocking TCP client on 127.0.0.1:port with a receive timeout.
class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    timeval tv{2, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~RawClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connected() const { return connected_; }
  bool send(const std::string& bytes) { return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size()); }
  // The HTTP response head (up to the blank line), or what came before the timeout.
  std::string readHead() {
    std::string head;
    char c;
    while (head.find("\r\n\r\n") == std::string::npos && ::recv(fd_, &c, 1, 0) == 1) head.push_back(c);
    return head;
  }
  // What follows until the server closes the connection or the timeout.
  std::string readRest() {
    std::string rest;
    char buf[512];
    for (ssize_t n; (n = ::recv(fd_, buf, sizeof buf, 0)) > 0;) rest.append(buf, static_cast<size_t>(n));
    return rest;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
};

// One masked text frame, as a browser sends it (RFC 6455 5.2).
std::string maskedTextFrame(const std::string& payload) {
  std::string f;
  f.push_back(static_cast<char>(0x81));
  if (payload.size() < 126) {
    f.push_back(static_cast<char>(0x80 | payload.size()));
  } else {
    f.push_back(static_cast<char>(0x80 | 126));
    f.push_back(static_cast<char>(payload.size() >> 8));
    f.push_back(static_cast<char>(payload.size() & 0xff));
  }
  const unsigned char mask[4] = {0x12, 0x34, 0x56, 0x78};
  for (unsigned char m : mask) f.push_back(static_cast<char>(m));
  for (size_t i = 0; i < payload.size(); ++i) f.push_back(static_cast<char>(payload[i] ^ mask[i % 4]));
  return f;
}

class AdversaryWebSocket : public ::testing::Test {
 protected:
  void SetUp() override {
    www_ = fs::temp_directory_path() / ("paonav-adv-www-" + std::to_string(::getpid()));
    fs::create_directories(www_);
    ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.wwwDir = www_.string();
    o.threads = 4;
    o.allowedHosts = {"display.example"};  // a name the theatre display may use
    auto s = WebServer::start(o, [this](const std::string& text) {
      last_ = text;
      ++requests_;
      return std::string();
    });
    ASSERT_TRUE(s.ok()) << s.error().describe();
    server_ = std::move(s).value();
  }
  void TearDown() override {
    server_.reset();
    fs::remove_all(www_);
  }
  // Opens /ws with the given Host and Origin headers and, when upgraded,
  // sends one command; returns the response's status line.
  std::string attempt(const std::string& host, const std::string& origin, const std::string& command,
                      const std::string& path = "/ws") {
    RawClient c(server_->port());
    EXPECT_TRUE(c.connected());
    std::string req = "GET " + path + " HTTP/1.1\r\nHost: " + host +
                      "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
    if (!origin.empty()) req += "Origin: " + origin + "\r\n";
    req += "\r\n";
    EXPECT_TRUE(c.send(req));
    const std::string head = c.readHead();
    const std::string status = head.substr(0, head.find("\r\n"));
    if (status.find(" 101 ") != std::string::npos) {
      EXPECT_TRUE(c.send(maskedTextFrame(command)));
      const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (requests_ == 0 && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return status;
  }

  fs::path www_;
  std::unique_ptr<WebServer> server_;
  std::atomic<int> requests_{0};
  std::string last_;
};

constexpr const char* kSetTarget = R"({"id":1,"command":"set_target","inclination_deg":70,"anteversion_deg":-30})";

TEST_F(AdversaryWebSocket, APageFromAnotherOriginCannotSendCommands) {
  const std::string host = "127.0.0.1:" + std::to_string(server_->port());
  const std::string status = attempt(host, "http://evil.example", kSetTarget);
  EXPECT_EQ(requests_.load(), 0) << "a WebSocket opened by a page of http://evil.example was upgraded (" << status
                                 << ") and its command reached paonavd's relay: " << last_;
}

TEST_F(AdversaryWebSocket, ARequestForAnotherHostNameCannotSendCommands) {
  // DNS rebinding: the browser thinks it talks to evil.example, which now resolves to 127.0.0.1.
  const std::string status = attempt("evil.example:" + std::to_string(server_->port()),
                                     "http://evil.example:" + std::to_string(server_->port()), kSetTarget);
  EXPECT_EQ(requests_.load(), 0) << "a WebSocket for Host evil.example was upgraded (" << status
                                 << ") and its command reached paonavd's relay: " << last_;
}

// The page's own way in, which the checks above must leave open: GET
// /session under the page's Host, then /ws with the page's Origin and the
// token. Without the token (or with another) the same upgrade is refused.
class PageSession : public AdversaryWebSocket {
 protected:
  std::string host() const { return "127.0.0.1:" + std::to_string(server_->port()); }
  // GET path with the given Host (and Origin when not empty): status line and body.
  std::pair<std::string, std::string> get(const std::string& path, const std::string& hostHeader,
                                          const std::string& origin = "") {
    RawClient c(server_->port());
    std::string req = "GET " + path + " HTTP/1.1\r\nHost: " + hostHeader + "\r\nConnection: close\r\n";
    if (!origin.empty()) req += "Origin: " + origin + "\r\n";
    EXPECT_TRUE(c.send(req + "\r\n"));
    const std::string head = c.readHead();
    return {head.substr(0, head.find("\r\n")), c.readRest()};
  }
  std::string token() {
    auto [status, body] = get("/session", host());
    EXPECT_NE(status.find(" 200 "), std::string::npos) << status;
    const auto at = body.find("\"token\":\"");
    if (at == std::string::npos) return "";
    const auto start = at + 9;
    return body.substr(start, body.find('"', start) - start);
  }
};

TEST_F(PageSession, ThePageWithItsSessionTokenCanSendCommands) {
  const std::string t = token();
  ASSERT_EQ(t.size(), 32u) << "GET /session gave no 128-bit token";
  const std::string status = attempt(host(), "http://" + host(), kSetTarget, "/ws?token=" + t);
  EXPECT_NE(status.find(" 101 "), std::string::npos) << status;
  EXPECT_EQ(requests_.load(), 1) << "the page's own command did not reach the relay";
  EXPECT_EQ(last_, kSetTarget);
}

TEST_F(PageSession, WithoutTheTokenOrWithAnotherTheUpgradeIsRefused) {
  const std::string t = token();
  std::string other = t;
  other[0] = other[0] == 'a' ? 'b' : 'a';
  for (const std::string& path : std::vector<std::string>{"/ws", "/ws?token=", "/ws?token=" + other, "/ws?x=" + t}) {
    const std::string status = attempt(host(), "http://" + host(), kSetTarget, path);
    EXPECT_EQ(status.find(" 101 "), std::string::npos) << path << ": " << status;
  }
  // A client that sends no Origin is not the page either.
  EXPECT_EQ(attempt(host(), "", kSetTarget, "/ws?token=" + t).find(" 101 "), std::string::npos);
  EXPECT_EQ(requests_.load(), 0);
}

TEST_F(PageSession, TheTokenIsNotServedToAnotherHostOrOrigin) {
  auto [rebound, body1] = get("/session", "evil.example:" + std::to_string(server_->port()));
  EXPECT_NE(rebound.find(" 421 "), std::string::npos) << rebound;
  EXPECT_EQ(body1.find(token()), std::string::npos);
  auto [crossOrigin, body2] = get("/session", host(), "http://evil.example");
  EXPECT_NE(crossOrigin.find(" 403 "), std::string::npos) << crossOrigin;
  EXPECT_EQ(body2.find(token()), std::string::npos);
  // The same Host check guards the page's files.
  auto [page, body3] = get("/index.html", "evil.example");
  EXPECT_NE(page.find(" 421 "), std::string::npos) << page;
  // Names in allowed_hosts, localhost and IP literals are the page's own.
  for (const char* ok : {"localhost", "[::1]:8080", "10.1.2.3:8080", "Display.Example:8080"}) {
    auto [s, b] = get("/session", ok);
    EXPECT_NE(s.find(" 200 "), std::string::npos) << ok << ": " << s;
  }
}

}  // namespace
}  // namespace paonav::web
