#pragma once
// TOML configuration (toml++), read through a ConfigReader that knows where
// it is in the file: every error names the file, the dotted key and the
// reason, and keys nobody asked for are reported (a typo is an error, not a
// silently ignored option). Every option has its default in code.
//
//   auto doc = loadToml("marker.toml");            // Result<TomlDocument>
//   ConfigReader r(*doc);
//   opts.rateHz = r.number("imu.rate_hz", 100.0, {1.0, 100.0});
//   PAONAV_TRY(r.finish());                       // first error, or unknown keys

#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "paonav/common/result.h"

namespace toml {
inline namespace v3 {
class table;
class node;
}
}  // namespace toml

namespace paonav {

struct TomlDocument {
  std::shared_ptr<toml::table> table;
  std::string source;  // file name, or "<name>" for text
};

Result<TomlDocument> loadToml(const std::filesystem::path& path);
Result<TomlDocument> parseToml(std::string_view text, std::string source);
// An empty document (all defaults).
TomlDocument emptyToml(std::string source = "<defaults>");

struct Range {
  double lo = -1e300;
  double hi = 1e300;
};

class ConfigReader {
 public:
  explicit ConfigReader(const TomlDocument& doc);

  bool has(std::string_view key) const;
  double number(std::string_view key, double fallback, Range range = {});
  int64_t integer(std::string_view key, int64_t fallback, Range range = {});
  bool boolean(std::string_view key, bool fallback);
  std::string string(std::string_view key, std::string fallback,
                     const std::vector<std::string>& allowed = {});
  // A fixed-length array of numbers (size 0: any length).
  std::vector<double> numbers(std::string_view key, std::vector<double> fallback, size_t size = 0);
  std::vector<std::string> strings(std::string_view key, std::vector<std::string> fallback);
  // Array of tables, e.g. [[phase]]: one reader per element, keys prefixed "phase[3]".
  std::vector<ConfigReader> tables(std::string_view key);
  // A nested table as its own reader, keys prefixed.
  std::optional<ConfigReader> table(std::string_view key);

  // Records an error found by the caller (e.g. two options that contradict).
  void fail(std::string_view key, const std::string& reason);
  // The first error (with file and key), or an error naming unknown keys.
  Status finish();
  const std::string& source() const { return doc_.source; }

 private:
  ConfigReader(const TomlDocument& doc, const toml::table* node, std::string prefix,
               std::shared_ptr<std::vector<std::string>> errors,
               std::shared_ptr<std::set<std::string>> used);
  const toml::node* find(std::string_view key);
  std::string full(std::string_view key) const;
  void collectUnknown(const toml::table& t, const std::string& prefix, std::vector<std::string>* out) const;

  TomlDocument doc_;
  const toml::table* node_;
  std::string prefix_;
  std::shared_ptr<std::vector<std::string>> errors_;
  std::shared_ptr<std::set<std::string>> used_;
};

}  // namespace paonav
