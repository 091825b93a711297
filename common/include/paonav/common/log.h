#pragma once
// Logging to stderr, one line per record; under systemd journald adds the
// timestamp, so the line carries level and component only (unless asked).

#include <sstream>
#include <string>
#include <string_view>

namespace paonav::log {

enum class Level { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3, kOff = 4 };

void setLevel(Level level);
Level level();
// Parses "debug|info|warn|error|off".
bool parseLevel(std::string_view text, Level* out);
// Prefix each line with a monotonic timestamp (for terminals, not journald).
void setTimestamps(bool on);
void setProgramName(std::string_view name);

void write(Level level, std::string_view component, std::string_view message);

// Stream-style record: PAONAV_LOG(kInfo, "bno055") << "chip id " << id;
class Record {
 public:
  Record(Level level, std::string_view component) : level_(level), component_(component) {}
  ~Record() { write(level_, component_, os_.str()); }
  Record(const Record&) = delete;
  Record& operator=(const Record&) = delete;
  template <typename T>
  Record& operator<<(const T& v) {
    os_ << v;
    return *this;
  }

 private:
  Level level_;
  std::string_view component_;
  std::ostringstream os_;
};

}  // namespace paonav::log

#define PAONAV_LOG(lvl, component)                                      \
  if (::paonav::log::Level::lvl < ::paonav::log::level()) {             \
  } else                                                                \
    ::paonav::log::Record(::paonav::log::Level::lvl, component)
