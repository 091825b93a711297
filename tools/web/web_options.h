#pragma once
// paonav-web's options: the config file (TOML, deploy/config/web.toml
// documents every key) and its validation. Command-line options override.

#include <filesystem>
#include <string>
#include <vector>

#include "paonav/common/config.h"
#include "paonav/common/link_security.h"
#include "paonav/common/result.h"

namespace paonav::web {

struct WebOptions {
  // HTTP: civetweb's listening_ports syntax, "127.0.0.1:8080" (loopback),
  // "8080" (every interface) or "127.0.0.1:0" (a free port, printed).
  std::string listen = "127.0.0.1:8080";
  // The page (index.html, app.js, style.css). Empty: found next to the
  // binary (build tree: <dir>/www; installed: <prefix>/share/paonav/www).
  std::string wwwDir;
  // Host names the page may be opened under besides IP addresses and
  // localhost (e.g. the theatre display's "paonav-host.local"). Any other
  // Host is refused: it is how DNS rebinding reaches a loopback server.
  std::vector<std::string> allowedHosts;
  std::string nav = "tcp://localhost:5560";      // paonavd PUB "nav", "health"
  std::string command = "tcp://localhost:5561";  // paonavd REP commands
  std::string frames = "tcp://localhost:5550";   // paonav-tracker PUB "frame"; "" = no camera image
  double imageMaxFps = 15.0;                     // images pushed to the page at most this often; newest wins
  int jpegQuality = 80;                          // re-encoding of GRAY8 frames
  int commandTimeoutMs = 3000;                   // paonavd must answer a command within this
  double navSilentMs = 300.0;                    // no nav for this long: the page shows NOT LIVE
  std::string deviceId = "paonav-web";
  // [security]: the gateway's own key pair (it commands with it: its public
  // key must be on paonavd's allow-list with role command, and on the
  // tracker's with role host for the camera image), and the servers' public
  // keys it pins. CURVE unless mode = "plaintext".
  SecuritySettings security;
  std::string paonavdKey = "/etc/paonav/keys/paonavd.pub";  // paonavd.server_key
  std::string trackerKey = "/etc/paonav/keys/tracker.pub";  // camera.server_key
  std::string logLevel = "info";
};

// Reads [http], [paonavd], [camera], [page], [security], device_id and [log] over the
// defaults in `o`; unknown keys are errors.
Result<WebOptions> readWebConfig(const TomlDocument& doc, WebOptions o);
Status validateWebOptions(const WebOptions& o);

struct GatewaySockets;
// The socket options of the three links from [security]: pinned to paonavd's
// and the tracker's public keys under CURVE; errors name the key and file.
Result<GatewaySockets> gatewaySockets(const WebOptions& o);

// The www directory: the configured one, or the first of <exe dir>/www and
// <exe dir>/../share/paonav/www that holds index.html.
Result<std::filesystem::path> findWwwDir(const std::string& configured, const std::filesystem::path& exe);

}  // namespace paonav::web
