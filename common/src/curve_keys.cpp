#include "paonav/common/curve_keys.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.h>

#include <cstdio>
#include <regex>

#include "paonav/common/atomic_file.h"
#include "paonav/common/config.h"

namespace paonav {
namespace {

std::string octal(mode_t m) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "0%03o", static_cast<unsigned>(m & 0777));
  return buf;
}

Status checkKey(ConfigReader& r, const std::string& key, const std::string& value) {
  if (!isZ85Key(value)) r.fail(key, "is not a Z85 CURVE key (40 characters, as written by paonav keygen)");
  return okStatus();
}

// Reads a key file or allow-list that decides who is trusted, checking the
// file that was opened (fstat on its descriptor), so that it cannot be
// swapped between the check and the read. Refused: not a regular file; owned
// by anyone but root or this process's user; writable by group or others
// (anyone who can write it adds a command key or pins a rogue device); for a
// secret key, readable by them too; in a directory that group or others can
// write without the sticky bit (they could replace the file).
Result<std::string> readGuardedFile(const std::filesystem::path& path, const char* what, bool secret) {
  const std::string name = std::string(what) + " " + path.string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return errnoError(errno == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIo, "cannot open " + name);
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) return errnoError(ErrorCode::kIo, "cannot stat " + name);
  if (!S_ISREG(st.st_mode)) return Error(ErrorCode::kInvalidArgument, name + " is not a regular file");
  if (st.st_uid != 0 && st.st_uid != ::geteuid())
    return Error(ErrorCode::kPrecondition, name + " is owned by uid " + std::to_string(st.st_uid) +
                                               ", not root or this service's user (uid " + std::to_string(::geteuid()) +
                                               "); run: chown root " + path.string());
  const mode_t forbidden = secret ? 077 : 022;
  if ((st.st_mode & forbidden) != 0)
    return Error(ErrorCode::kPrecondition,
                 name + " has mode " + octal(st.st_mode) +
                     (secret ? ": group or others can read or change it; run: chmod 600 "
                             : ": group or others can change it; run: chmod 644 ") +
                     path.string());
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  struct stat ds {};
  if (::stat(dir.c_str(), &ds) != 0) return errnoError(ErrorCode::kIo, "cannot stat the directory of " + name);
  if ((ds.st_mode & 022) != 0 && (ds.st_mode & S_ISVTX) == 0)
    return Error(ErrorCode::kPrecondition, name + " is in " + dir.string() + " (mode " + octal(ds.st_mode) +
                                               "), where group or others can replace it; run: chmod go-w " + dir.string());
  constexpr off_t kMaxBytes = 1 << 20;  // an allow-list of thousands of keys is still far below this
  if (st.st_size > kMaxBytes) return Error(ErrorCode::kInvalidArgument, name + " is larger than 1 MiB");
  std::string text(static_cast<size_t>(st.st_size), '\0');
  size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errnoError(ErrorCode::kIo, "cannot read " + name);
    if (n == 0) break;
    got += static_cast<size_t>(n);
  }
  text.resize(got);
  return text;
}

Result<TomlDocument> loadGuardedToml(const std::filesystem::path& path, const char* what, bool secret) {
  PAONAV_ASSIGN_OR_RETURN(std::string text, readGuardedFile(path, what, secret));
  return parseToml(text, path.string());
}

bool validId(const std::string& id) {
  static const std::regex re("[A-Za-z0-9][A-Za-z0-9._-]{0,63}");
  return std::regex_match(id, re);
}

// Writes a new file with exactly `mode` (umask does not widen or narrow it).
Status writeNewFile(const std::filesystem::path& path, const std::string& text, mode_t mode, bool overwrite) {
  if (overwrite) ::unlink(path.c_str());
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) {
    if (errno == EEXIST) return Error(ErrorCode::kPrecondition, path.string() + " exists (give --force to replace it)");
    return errnoError(ErrorCode::kIo, "cannot create " + path.string());
  }
  Status st = okStatus();
  if (::fchmod(fd, mode) != 0) st = errnoError(ErrorCode::kIo, "cannot set the mode of " + path.string());
  const char* p = text.data();
  size_t left = text.size();
  while (st.ok() && left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      st = errnoError(ErrorCode::kIo, "cannot write " + path.string());
      break;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  if (st.ok() && ::fsync(fd) != 0) st = errnoError(ErrorCode::kIo, "cannot sync " + path.string());
  ::close(fd);
  if (!st.ok()) ::unlink(path.c_str());
  return st;
}

}  // namespace

const char* keyRoleName(KeyRole role) {
  switch (role) {
    case KeyRole::kWatch: return "watch";
    case KeyRole::kCommand: return "command";
    case KeyRole::kHost: return "host";
  }
  return "?";
}

Result<KeyRole> parseKeyRole(const std::string& text) {
  if (text == "watch") return KeyRole::kWatch;
  if (text == "command") return KeyRole::kCommand;
  if (text == "host") return KeyRole::kHost;
  return Error(ErrorCode::kInvalidArgument, "role \"" + text + "\" is not watch, command or host");
}

bool isZ85Key(const std::string& text) {
  if (text.size() != 40) return false;
  uint8_t out[32];
  return zmq_z85_decode(out, text.c_str()) != nullptr;
}

Result<KeyPairFile> readSecretKeyFile(const std::filesystem::path& path) {
  PAONAV_ASSIGN_OR_RETURN(TomlDocument doc, loadGuardedToml(path, "secret key file", true));
  ConfigReader r(doc);
  KeyPairFile k;
  k.id = r.string("id", "");
  k.keys.publicKey = r.string("public", "");
  k.keys.secretKey = r.string("secret", "");
  if (!validId(k.id)) r.fail("id", "must be 1-64 letters, digits, '.', '_' or '-'");
  PAONAV_TRY(checkKey(r, "public", k.keys.publicKey));
  PAONAV_TRY(checkKey(r, "secret", k.keys.secretKey));
  PAONAV_TRY(r.finish());
  // The public key must belong to the secret key, or peers pin the wrong key.
  char derived[41] = {0};
  if (zmq_curve_public(derived, k.keys.secretKey.c_str()) != 0 || k.keys.publicKey != derived)
    return Error(ErrorCode::kCorrupt, path.string() + ": public does not match secret");
  return k;
}

Result<AllowedKey> readPublicKeyFile(const std::filesystem::path& path) {
  // A .key file names its public half too, and it must stay secret.
  const bool secret = path.extension() == ".key";
  PAONAV_ASSIGN_OR_RETURN(TomlDocument doc, loadGuardedToml(path, secret ? "key file" : "public key file", secret));
  ConfigReader r(doc);
  AllowedKey k;
  k.id = r.string("id", "");
  k.publicKey = r.string("public", "");
  (void)r.string("secret", "");  // a .key file names its public half too
  if (r.has("role")) {
    auto role = parseKeyRole(r.string("role", "watch"));
    if (role.ok()) k.role = *role;
    else r.fail("role", role.error().message);
  }
  if (!validId(k.id)) r.fail("id", "must be 1-64 letters, digits, '.', '_' or '-'");
  PAONAV_TRY(checkKey(r, "public", k.publicKey));
  PAONAV_TRY(r.finish());
  return k;
}

Result<std::vector<AllowedKey>> readAllowList(const std::filesystem::path& path) {
  PAONAV_ASSIGN_OR_RETURN(TomlDocument doc, loadGuardedToml(path, "allow-list", false));
  ConfigReader r(doc);
  std::vector<AllowedKey> out;
  for (ConfigReader& c : r.tables("client")) {
    AllowedKey k;
    k.id = c.string("id", "");
    if (!validId(k.id)) c.fail("id", "must be 1-64 letters, digits, '.', '_' or '-'");
    auto role = parseKeyRole(c.string("role", ""));
    if (role.ok()) k.role = *role;
    else c.fail("role", role.error().message);
    k.publicKey = c.string("public", "");
    PAONAV_TRY(checkKey(c, "public", k.publicKey));
    for (const auto& o : out) {
      if (o.id == k.id && validId(k.id)) c.fail("id", "\"" + k.id + "\" is listed twice");
      if (o.publicKey == k.publicKey && !k.publicKey.empty()) c.fail("public", "the key of \"" + o.id + "\" is listed twice");
    }
    out.push_back(std::move(k));
  }
  PAONAV_TRY(r.finish());
  return out;
}

Result<WrittenKeyPair> writeKeyPair(const std::filesystem::path& dir, const std::string& id, bool overwrite) {
  if (!validId(id)) return Error(ErrorCode::kInvalidArgument, "key id \"" + id + "\" must be 1-64 letters, digits, '.', '_' or '-'");
  PAONAV_ASSIGN_OR_RETURN(CurveKeys keys, generateCurveKeys());
  WrittenKeyPair w;
  w.pair = {id, keys};
  w.secretFile = dir / (id + ".key");
  w.publicFile = dir / (id + ".pub");
  const std::string secret = "# paonav CURVE key pair \"" + id + "\" (paonav keygen). SECRET: mode 0600, service user only.\n"
                             "id = \"" + id + "\"\npublic = \"" + keys.publicKey + "\"\nsecret = \"" + keys.secretKey + "\"\n";
  const std::string pub = "# paonav CURVE public key \"" + id + "\" (paonav keygen): pin it or add it to an allow-list.\n"
                          "id = \"" + id + "\"\npublic = \"" + keys.publicKey + "\"\n";
  PAONAV_TRY(writeNewFile(w.secretFile, secret, 0600, overwrite));
  if (auto st = writeNewFile(w.publicFile, pub, 0644, overwrite); !st.ok()) {
    ::unlink(w.secretFile.c_str());
    return st.error();
  }
  return w;
}

std::string allowListEntry(const AllowedKey& key) {
  return std::string("[[client]]\nid = \"") + key.id + "\"\nrole = \"" + keyRoleName(key.role) + "\"\npublic = \"" +
         key.publicKey + "\"\n\n";
}

Status appendAllowList(const std::filesystem::path& path, const AllowedKey& key) {
  std::string text;
  if (std::filesystem::exists(path)) {
    PAONAV_ASSIGN_OR_RETURN(auto existing, readAllowList(path));
    for (const auto& e : existing) {
      if (e.id == key.id) return Error(ErrorCode::kPrecondition, path.string() + " already lists \"" + key.id + "\"");
      if (e.publicKey == key.publicKey)
        return Error(ErrorCode::kPrecondition, path.string() + " already lists this key as \"" + e.id + "\"");
    }
    PAONAV_ASSIGN_OR_RETURN(text, readFile(path));
    if (!text.empty() && text.back() != '\n') text += '\n';
  } else {
    text = "# paonav allow-list: keys admitted by a server socket (see deploy/SECURITY.md).\n\n";
  }
  text += allowListEntry(key);
  PAONAV_TRY(writeFileAtomic(path, text));
  ::chmod(path.c_str(), 0644);
  return okStatus();
}

}  // namespace paonav
