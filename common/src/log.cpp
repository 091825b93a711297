#include "paonav/common/log.h"
#include "paonav/common/escape.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>

#include "paonav/common/clock.h"

namespace paonav::log {
namespace {
std::atomic<Level> gLevel{Level::kInfo};
std::atomic<bool> gTimestamps{false};
std::mutex gMutex;
std::string gProgram;

const char* levelName(Level l) {
  switch (l) {
    case Level::kDebug: return "debug";
    case Level::kInfo: return "info";
    case Level::kWarn: return "warn";
    case Level::kError: return "error";
    case Level::kOff: return "off";
  }
  return "?";
}
}  // namespace

void setLevel(Level level) { gLevel.store(level); }
Level level() { return gLevel.load(); }
void setTimestamps(bool on) { gTimestamps.store(on); }
void setProgramName(std::string_view name) {
  std::lock_guard lock(gMutex);
  gProgram = std::string(name);
}

bool parseLevel(std::string_view text, Level* out) {
  for (Level l : {Level::kDebug, Level::kInfo, Level::kWarn, Level::kError, Level::kOff}) {
    if (text == levelName(l)) {
      *out = l;
      return true;
    }
  }
  return false;
}

void write(Level level, std::string_view component, std::string_view message) {
  if (level < gLevel.load()) return;
  std::lock_guard lock(gMutex);
  if (gTimestamps.load())
    std::fprintf(stderr, "%12.3f ", nsToSec(MonotonicClock::instance().now()));
  if (!gProgram.empty()) std::fprintf(stderr, "%s: ", gProgram.c_str());
  std::fprintf(stderr, "%s [%.*s] %.*s\n", levelName(level), static_cast<int>(component.size()),
               component.data(), static_cast<int>(message.size()), message.data());
  std::fflush(stderr);
}

}  // namespace paonav::log

namespace paonav {

std::string escapeForLog(std::string_view text, size_t maxBytes) {
  std::string out;
  const size_t n = std::min(text.size(), maxBytes);
  for (size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out.push_back(static_cast<char>(c));
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  if (text.size() > n) out += "... (" + std::to_string(text.size()) + " bytes)";
  return out;
}

}  // namespace paonav
