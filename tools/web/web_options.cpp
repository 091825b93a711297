#include "web_options.h"

#include "gateway.h"

#include <system_error>

namespace paonav::web {

Result<WebOptions> readWebConfig(const TomlDocument& doc, WebOptions o) {
  ConfigReader r(doc);
  o.deviceId = r.string("device_id", o.deviceId);
  o.listen = r.string("http.listen", o.listen);
  o.wwwDir = r.string("http.www_dir", o.wwwDir);
  o.allowedHosts = r.strings("http.allowed_hosts", o.allowedHosts);
  for (const auto& h : o.allowedHosts)
    if (h.empty() || h.find_first_of(":/ []") != std::string::npos)
      r.fail("http.allowed_hosts", "\"" + h + "\" is not a host name (no port, scheme or path)");
  o.nav = r.string("paonavd.nav", o.nav);
  o.command = r.string("paonavd.command", o.command);
  o.commandTimeoutMs =
      static_cast<int>(r.integer("paonavd.command_timeout_ms", o.commandTimeoutMs, {100, 60000}));
  o.frames = r.string("camera.frames", o.frames);
  o.imageMaxFps = r.number("camera.max_fps", o.imageMaxFps, {0.5, 60});
  o.jpegQuality = static_cast<int>(r.integer("camera.jpeg_quality", o.jpegQuality, {1, 100}));
  o.navSilentMs = r.number("page.nav_silent_ms", o.navSilentMs, {50, 5000});
  o.logLevel = r.string("log.level", o.logLevel, {"debug", "info", "warn", "error", "off"});
  readSecuritySettings(r, &o.security);
  o.paonavdKey = r.string("paonavd.server_key", o.paonavdKey);
  o.trackerKey = r.string("camera.server_key", o.trackerKey);
  PAONAV_TRY(r.finish());
  return o;
}

Status validateWebOptions(const WebOptions& o) {
  if (o.listen.empty())
    return Error(ErrorCode::kInvalidArgument, "http.listen must not be empty (e.g. 127.0.0.1:8080)");
  auto zmqEndpoint = [](const std::string& e) {
    return e.rfind("tcp://", 0) == 0 || e.rfind("ipc://", 0) == 0;
  };
  if (!zmqEndpoint(o.nav))
    return Error(ErrorCode::kInvalidArgument, "paonavd.nav '" + o.nav + "' is not tcp://HOST:PORT");
  if (!zmqEndpoint(o.command))
    return Error(ErrorCode::kInvalidArgument, "paonavd.command '" + o.command + "' is not tcp://HOST:PORT");
  if (!o.frames.empty() && !zmqEndpoint(o.frames))
    return Error(ErrorCode::kInvalidArgument,
                 "camera.frames '" + o.frames + "' is not tcp://HOST:PORT (or \"\" for none)");
  if (!(o.imageMaxFps >= 0.5 && o.imageMaxFps <= 60))
    return Error(ErrorCode::kOutOfRange, "camera.max_fps must be in 0.5..60");
  if (o.jpegQuality < 1 || o.jpegQuality > 100)
    return Error(ErrorCode::kOutOfRange, "camera.jpeg_quality must be in 1..100");
  if (o.deviceId.empty()) return Error(ErrorCode::kInvalidArgument, "device_id must not be empty");
  return okStatus();
}

Result<GatewaySockets> gatewaySockets(const WebOptions& o) {
  GatewaySockets g;
  if (o.security.mode == LinkSecurityMode::kPlaintext) return g;
  PAONAV_ASSIGN_OR_RETURN(LinkSecurity sec, LinkSecurity::load(o.security, false));
  auto pinned = [](const std::string& file, const char* key) -> Result<std::string> {
    auto pub = readPublicKeyFile(file);
    if (!pub.ok()) return pub.error().wrap(std::string(key) + " (the server's NAME.pub)");
    return pub->publicKey;
  };
  PAONAV_ASSIGN_OR_RETURN(std::string daemonKey, pinned(o.paonavdKey, "paonavd.server_key"));
  g.nav = sec.client({}, daemonKey);
  g.command = sec.client({}, daemonKey);
  if (!o.frames.empty()) {
    PAONAV_ASSIGN_OR_RETURN(std::string trackerKey, pinned(o.trackerKey, "camera.server_key"));
    g.frames = sec.client({}, trackerKey);
  }
  return g;
}

Result<std::filesystem::path> findWwwDir(const std::string& configured, const std::filesystem::path& exe) {
  namespace fs = std::filesystem;
  std::error_code ec;
  auto holdsPage = [&](const fs::path& d) { return fs::is_regular_file(d / "index.html", ec); };
  if (!configured.empty()) {
    if (!holdsPage(configured))
      return Error(ErrorCode::kNotFound, "www directory '" + configured + "' has no index.html");
    return fs::absolute(configured, ec);
  }
  const fs::path dir = fs::weakly_canonical(exe, ec).parent_path();
  for (const fs::path& d : {dir / "www", dir.parent_path() / "share" / "paonav" / "www"})
    if (holdsPage(d)) return d;
  return Error(ErrorCode::kNotFound, "the page is not next to " + exe.string() +
                                         " (looked in www/ and ../share/paonav/www/); give --www DIR");
}

}  // namespace paonav::web
