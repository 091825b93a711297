// paonav-web: the live navigation display in a browser. A gateway between
// paonavd (nav stream, commands) and the tracker (camera stream) on one side
// and one page over HTTP and WebSocket on the other.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <system_error>

#include "gateway.h"
#include "paonav/common/config.h"
#include "paonav/common/log.h"
#include "paonav/common/signals.h"
#include "web_options.h"

namespace {

constexpr const char* kDescription = R"(paonav-web - the live navigation display of paonav, in a browser.

Subscribes to paonavd's nav stream (topic "nav", "health") and to the tracking
unit's camera stream (topic "frame"), and serves one page: the camera image
with the marker outline, the searched ROI and the marker's axes; inclination
and anteversion in large figures with the target and the change since t0; a
mode banner (TRACKING / IMU ONLY / NOT LIVE); the workflow (calibration,
registration, start of tracking, target), each step confirmed on the page and
sent by this gateway to paonavd as a paonav.v1.Command.

The page goes NOT LIVE by itself when its WebSocket or the nav stream has been
silent for more than 300 ms; it never shows a stale number as live. It keeps
working across paonavd restarts and says when it lost paonavd.

Only the page itself can command: the gateway answers only requests whose Host
is an IP address, localhost or a name in [http] allowed_hosts (against DNS
rebinding), and opens the command WebSocket only for the page's own Origin
with the session token the page fetches from GET /session. A display that
opens the page by name needs that name listed:
  allowed_hosts = ["paonav-host.local"]        # in /etc/paonav/web.toml [http]

Examples:
  paonav-web                                   # paonavd and tracker on this host, page on http://127.0.0.1:8080/
  paonav-web --listen 0.0.0.0:8080             # reachable from the theatre's network (no authentication!)
  paonav-web --nav tcp://host:5560 --command tcp://host:5561 --frames tcp://tracker:5550
  paonav-web --frames ""                       # no camera image
  paonav-web --config /etc/paonav/web.toml

Links are CURVE-encrypted (deploy/SECURITY.md): the gateway has its own key
pair and pins paonavd's and the tracker's public keys; its public key goes on
paonavd's allow-list with role command (it sends the page's commands) and on
the tracker's with role host (the camera image):
  paonav keygen web --dir /etc/paonav/keys --role command --allow-list /etc/paonav/keys/clients.toml
  paonav allow /etc/paonav/keys/web.pub --role host --allow-list /etc/paonav/keys/devices.toml
  paonav-web --secret-key /etc/paonav/keys/web.key --paonavd-key /etc/paonav/keys/paonavd.pub \
             --tracker-key /etc/paonav/keys/tracker.pub

Options on the command line override the config file (deploy/config/web.toml
documents every key and its default).)";

int fail(const std::string& message) {
  std::fprintf(stderr, "paonav-web: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace paonav;
  using namespace paonav::web;
  try {
    CLI::App app(kDescription, "paonav-web");
    app.get_formatter()->column_width(30);
    std::string configFile, listen, www, nav, command, frames, logLevel, secretKey, paonavdKey, trackerKey;
    double maxFps = 0;
    bool version = false, plaintext = false;
    app.add_option("--config", configFile, "TOML config file (see deploy/config/web.toml)");
    app.add_option("--listen", listen,
                   "HTTP address:port, civetweb syntax; 127.0.0.1:0 picks a free port [127.0.0.1:8080]");
    app.add_option("--www", www, "directory with the page (index.html); default: next to the binary");
    app.add_option("--nav", nav, "paonavd nav/health PUB endpoint [tcp://localhost:5560]");
    app.add_option("--command", command, "paonavd command REP endpoint [tcp://localhost:5561]");
    app.add_option("--frames", frames,
                   "tracker frame PUB endpoint, \"\" for no image [tcp://localhost:5550]");
    app.add_option("--max-fps", maxFps, "camera images pushed to the page per second at most [15]")
        ->check(CLI::Range(0.5, 60.0));
    app.add_option("--log-level", logLevel, "debug, info, warn, error or off [info]")
        ->check(CLI::IsMember({"debug", "info", "warn", "error", "off"}));
    app.add_option("--secret-key", secretKey, "this gateway's key pair NAME.key (paonav keygen) [security.secret_key]");
    app.add_option("--paonavd-key", paonavdKey, "paonavd's public key paonavd.pub, pinned [paonavd.server_key]");
    app.add_option("--tracker-key", trackerKey, "the tracker's public key tracker.pub, pinned [camera.server_key]");
    app.add_flag("--plaintext", plaintext, "no CURVE on the links (development only; paonavd must run so too)");
    app.add_flag("--version", version, "Print the version and exit");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e);
    }
    if (version) {
      std::printf("paonav-web %s\n", PAONAV_VERSION);
      return 0;
    }
    log::setProgramName("paonav-web");
    WebOptions o;
    if (!configFile.empty()) {
      auto doc = loadToml(configFile);
      if (!doc.ok()) return fail(doc.error().describe());
      auto read = readWebConfig(*doc, o);
      if (!read.ok()) return fail(read.error().describe());
      o = *read;
    }
    if (app.count("--listen")) o.listen = listen;
    if (app.count("--www")) o.wwwDir = www;
    if (app.count("--nav")) o.nav = nav;
    if (app.count("--command")) o.command = command;
    if (app.count("--frames")) o.frames = frames;
    if (app.count("--max-fps")) o.imageMaxFps = maxFps;
    if (app.count("--log-level")) o.logLevel = logLevel;
    if (app.count("--secret-key")) o.security.secretKey = secretKey;
    if (app.count("--paonavd-key")) o.paonavdKey = paonavdKey;
    if (app.count("--tracker-key")) o.trackerKey = trackerKey;
    if (plaintext) o.security.mode = LinkSecurityMode::kPlaintext;
    log::Level level = log::Level::kInfo;
    log::parseLevel(o.logLevel, &level);
    log::setLevel(level);
    if (Status s = validateWebOptions(o); !s.ok()) return fail(s.error().message);
    // The binary's own path, also when started through PATH or a symlink.
    std::error_code ec;
    std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) exe = argv[0];
    auto dir = findWwwDir(o.wwwDir, exe);
    if (!dir.ok()) return fail(dir.error().message);

    auto sockets = gatewaySockets(o);
    if (!sockets.ok()) return fail(sockets.error().describe());
    if (o.security.mode == LinkSecurityMode::kPlaintext) {
      PAONAV_LOG(kWarn, "paonav-web") << "links are NOT encrypted (--plaintext / security.mode = plaintext)";
    }

    installStopHandlers();
    auto gateway = Gateway::start(o, dir->string(), *sockets);
    if (!gateway.ok()) return fail(gateway.error().message);
    // One line on stdout a script can wait for (tools/demo.sh, the tests).
    std::printf("paonav-web: page at %s\n", (*gateway)->url().c_str());
    std::fflush(stdout);
    if (Status s = (*gateway)->run(); !s.ok()) return fail(s.error().describe());
    return 0;
  } catch (const std::exception& e) {
    return fail(std::string("unexpected error: ") + e.what());
  }
}
