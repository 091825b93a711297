#pragma once
// A stand-in for the browser showing paonav-web's page: it opens the page's
// WebSocket (/ws) and reads everything the gateway pushes (nav states as
// JSON, camera images as binary messages), answering pings, so the gateway
// does the work it does with a real page open. It never sends commands.

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "paonav/common/result.h"

namespace paonav::latency {

class PageClient {
 public:
  // Connects to 127.0.0.1:port, upgrades /ws, and reads on a thread.
  static Result<std::unique_ptr<PageClient>> connect(int port);
  ~PageClient();
  PageClient(const PageClient&) = delete;
  PageClient& operator=(const PageClient&) = delete;

  uint64_t textMessages() const { return text_.load(); }
  uint64_t binaryMessages() const { return binary_.load(); }
  uint64_t bytes() const { return bytes_.load(); }

 private:
  explicit PageClient(int fd) : fd_(fd) {}
  void readLoop();
  // Consumes the complete frames at the front of buf_.
  void parseFrames();
  void sendPong(const std::string& payload);

  int fd_ = -1;
  std::string buf_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> text_{0}, binary_{0}, bytes_{0};
  std::thread thread_;
};

}  // namespace paonav::latency
