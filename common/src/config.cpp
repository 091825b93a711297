#include "paonav/common/config.h"

#include <algorithm>
#include <sstream>
#include <toml++/toml.h>

namespace paonav {

namespace {

// toml++ is built with exceptions here: its parse_error stays inside this file.
Error parseError(const toml::parse_error& e, const std::string& source) {
  std::ostringstream os;
  os << source << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << e.description();
  return Error(ErrorCode::kInvalidArgument, os.str());
}

}  // namespace

Result<TomlDocument> parseToml(std::string_view text, std::string source) {
  try {
    toml::table t = toml::parse(text, source);
    return TomlDocument{std::make_shared<toml::table>(std::move(t)), std::move(source)};
  } catch (const toml::parse_error& e) {
    return parseError(e, source);
  }
}

Result<TomlDocument> loadToml(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return Error(ErrorCode::kNotFound, path.string() + ": no such file");
  try {
    toml::table t = toml::parse_file(path.string());
    return TomlDocument{std::make_shared<toml::table>(std::move(t)), path.string()};
  } catch (const toml::parse_error& e) {
    return parseError(e, path.string());
  }
}

TomlDocument emptyToml(std::string source) {
  return TomlDocument{std::make_shared<toml::table>(), std::move(source)};
}

ConfigReader::ConfigReader(const TomlDocument& doc)
    : ConfigReader(doc, doc.table.get(), "", std::make_shared<std::vector<std::string>>(),
                   std::make_shared<std::set<std::string>>()) {}

ConfigReader::ConfigReader(const TomlDocument& doc, const toml::table* node, std::string prefix,
                           std::shared_ptr<std::vector<std::string>> errors,
                           std::shared_ptr<std::set<std::string>> used)
    : doc_(doc), node_(node), prefix_(std::move(prefix)), errors_(std::move(errors)), used_(std::move(used)) {}

std::string ConfigReader::full(std::string_view key) const {
  return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
}

const toml::node* ConfigReader::find(std::string_view key) {
  // Mark every ancestor table as used so that finish() sees only leaf typos.
  std::string k(key);
  size_t pos = 0;
  while ((pos = k.find('.', pos)) != std::string::npos) {
    used_->insert(full(k.substr(0, pos)));
    ++pos;
  }
  used_->insert(full(key));
  return node_->at_path(key).node();
}

bool ConfigReader::has(std::string_view key) const { return node_->at_path(key).node() != nullptr; }

void ConfigReader::fail(std::string_view key, const std::string& reason) {
  errors_->push_back(doc_.source + ": " + full(key) + ": " + reason);
}

double ConfigReader::number(std::string_view key, double fallback, Range range) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  double v = 0;
  if (auto d = n->value_exact<double>()) v = *d;
  else if (auto i = n->value_exact<int64_t>()) v = static_cast<double>(*i);
  else {
    fail(key, "expected a number");
    return fallback;
  }
  if (!(v >= range.lo && v <= range.hi)) {
    std::ostringstream os;
    os << v << " is outside [" << range.lo << ", " << range.hi << "]";
    fail(key, os.str());
    return fallback;
  }
  return v;
}

int64_t ConfigReader::integer(std::string_view key, int64_t fallback, Range range) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  auto i = n->value_exact<int64_t>();
  if (!i) {
    fail(key, "expected an integer");
    return fallback;
  }
  if (!(static_cast<double>(*i) >= range.lo && static_cast<double>(*i) <= range.hi)) {
    std::ostringstream os;
    os << *i << " is outside [" << range.lo << ", " << range.hi << "]";
    fail(key, os.str());
    return fallback;
  }
  return *i;
}

bool ConfigReader::boolean(std::string_view key, bool fallback) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  auto b = n->value_exact<bool>();
  if (!b) {
    fail(key, "expected true or false");
    return fallback;
  }
  return *b;
}

std::string ConfigReader::string(std::string_view key, std::string fallback,
                                 const std::vector<std::string>& allowed) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  auto s = n->value_exact<std::string>();
  if (!s) {
    fail(key, "expected a string");
    return fallback;
  }
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), *s) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    fail(key, "\"" + *s + "\" is not one of: " + list);
    return fallback;
  }
  return *s;
}

std::vector<double> ConfigReader::numbers(std::string_view key, std::vector<double> fallback, size_t size) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a) {
    fail(key, "expected an array of numbers");
    return fallback;
  }
  std::vector<double> out;
  for (const auto& e : *a) {
    if (auto d = e.value_exact<double>()) out.push_back(*d);
    else if (auto i = e.value_exact<int64_t>()) out.push_back(static_cast<double>(*i));
    else {
      fail(key, "expected an array of numbers");
      return fallback;
    }
  }
  if (size != 0 && out.size() != size) {
    fail(key, "expected " + std::to_string(size) + " numbers, got " + std::to_string(out.size()));
    return fallback;
  }
  return out;
}

std::vector<std::string> ConfigReader::strings(std::string_view key, std::vector<std::string> fallback) {
  const toml::node* n = find(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a) {
    fail(key, "expected an array of strings");
    return fallback;
  }
  std::vector<std::string> out;
  for (const auto& e : *a) {
    auto s = e.value_exact<std::string>();
    if (!s) {
      fail(key, "expected an array of strings");
      return fallback;
    }
    out.push_back(*s);
  }
  return out;
}

std::vector<ConfigReader> ConfigReader::tables(std::string_view key) {
  std::vector<ConfigReader> out;
  const toml::node* n = find(key);
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a) {
    fail(key, "expected an array of tables ([[" + std::string(key) + "]])");
    return out;
  }
  for (size_t i = 0; i < a->size(); ++i) {
    const toml::table* t = (*a)[i].as_table();
    const std::string p = full(key) + "[" + std::to_string(i) + "]";
    if (!t) {
      errors_->push_back(doc_.source + ": " + p + ": expected a table");
      continue;
    }
    out.push_back(ConfigReader(doc_, t, p, errors_, used_));
  }
  return out;
}

std::optional<ConfigReader> ConfigReader::table(std::string_view key) {
  const toml::node* n = find(key);
  if (!n) return std::nullopt;
  const toml::table* t = n->as_table();
  if (!t) {
    fail(key, "expected a table");
    return std::nullopt;
  }
  return ConfigReader(doc_, t, full(key), errors_, used_);
}

void ConfigReader::collectUnknown(const toml::table& t, const std::string& prefix,
                                  std::vector<std::string>* out) const {
  for (const auto& [k, v] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (!used_->count(key)) {
      out->push_back(key);
      continue;
    }
    if (const toml::table* sub = v.as_table()) collectUnknown(*sub, key, out);
    if (const toml::array* arr = v.as_array()) {
      for (size_t i = 0; i < arr->size(); ++i)
        if (const toml::table* st = (*arr)[i].as_table())
          collectUnknown(*st, key + "[" + std::to_string(i) + "]", out);
    }
  }
}

Status ConfigReader::finish() {
  if (!errors_->empty()) {
    std::string msg = (*errors_)[0];
    if (errors_->size() > 1) msg += " (and " + std::to_string(errors_->size() - 1) + " more)";
    return Error(ErrorCode::kInvalidArgument, msg);
  }
  std::vector<std::string> unknown;
  collectUnknown(*node_, prefix_, &unknown);
  if (!unknown.empty()) {
    std::string list;
    for (const auto& u : unknown) list += (list.empty() ? "" : ", ") + u;
    return Error(ErrorCode::kInvalidArgument, doc_.source + ": unknown key(s): " + list);
  }
  return okStatus();
}

}  // namespace paonav
