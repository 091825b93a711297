#include "paonav/testing/loopback_system.h"

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "paonav/common/atomic_file.h"
#include "paonav/common/clock.h"
#include "paonav/common/curve_keys.h"
#include "paonav/common/link_security.h"
#include "paonav/common/proto_util.h"
#include "paonav/testing/ports.h"

namespace paonav::hil {
namespace {

using testing::builtProgram;
using testing::ChildProcess;
using testing::loopbackEndpoint;

const MonotonicClock& clk() { return MonotonicClock::instance(); }

}  // namespace

Result<std::unique_ptr<LoopbackSystem>> LoopbackSystem::start(const HilOptions& options) {
  std::unique_ptr<LoopbackSystem> s(new LoopbackSystem());
  s->options_ = options;
  s->dir_ = (std::filesystem::temp_directory_path() / ("paonav-hil-" + options.name + "-" + std::to_string(::getpid())))
                .string();
  std::error_code ec;
  std::filesystem::remove_all(s->dir_, ec);
  std::filesystem::create_directories(s->dir_ + "/state", ec);
  if (ec) return Error(ErrorCode::kIo, "cannot create " + s->dir_ + ": " + ec.message());

  s->scenarioArg_ = "sim";
  if (!options.scenarioToml.empty()) {
    const std::string path = s->dir_ + "/scenario.toml";
    PAONAV_TRY(writeFileAtomic(path, options.scenarioToml));
    PAONAV_ASSIGN_OR_RETURN(s->scenario_, Scenario::load(path));
    s->scenarioArg_ = "sim:" + path;
  }
  for (int* p : {&s->trackerPort_, &s->trackerControlPort_, &s->markerPort_, &s->markerControlPort_, &s->navPort_,
                 &s->commandPort_}) {
    *p = testing::freeTcpPort();
    if (*p <= 0) return Error(ErrorCode::kUnavailable, "no free TCP port");
  }

  // The daemon reads the camera intrinsics from an OpenCV file, as on a real
  // tracking unit, written here from the scenario by paonav-scenario.
  const std::string intrinsics = s->dir_ + "/camera.yaml";
  {
    std::vector<std::string> argv{builtProgram("tools/scenario/paonav-scenario")};
    if (!options.scenarioToml.empty()) argv.insert(argv.end(), {"--scenario", s->dir_ + "/scenario.toml"});
    argv.insert(argv.end(), {"intrinsics", "--size", options.size, "--out", intrinsics});
    PAONAV_ASSIGN_OR_RETURN(auto p, ChildProcess::start(argv, s->dir_ + "/scenario-tool.log"));
    auto st = p.wait(std::chrono::milliseconds(10000));
    if (!st || ChildProcess::exitCode(*st) != 0)
      return Error(ErrorCode::kInternal, "paonav-scenario intrinsics failed: " + p.log());
  }
  const ScenarioSpec& spec = s->scenario_.spec();
  std::ostringstream cfg;
  cfg << "[camera]\nintrinsics = \"" << intrinsics << "\"\n"
      << "[state]\ndir = \"" << s->dir_ << "/state\"\n"
      << "[marker_spec]\ndictionary = \"" << spec.marker.dictionary << "\"\nid = " << spec.marker.id
      << "\nsize_m = " << spec.marker.sizeM << "\n"
      << "[plan]\nside = \"" << sideName(spec.plan.side) << "\"\nnative_inclination_deg = "
      << spec.plan.nativeRadiographic.inclinationDeg
      << "\nnative_anteversion_deg = " << spec.plan.nativeRadiographic.anteversionDeg << "\n"
      << "[fusion]\nfilter = \"" << options.fusion << "\"\n"
      << "[input]\nstale_timeout_ms = " << options.staleTimeoutMs << "\n";
  PAONAV_TRY(writeFileAtomic(s->dir_ + "/paonavd.toml", cfg.str()));

  if (options.curve) PAONAV_TRY(s->makeKeys());
  s->epoch_ = clk().now() + secToNs(options.epochLeadS);
  PAONAV_TRY(s->startDaemon());
  PAONAV_TRY(s->startMarker());
  PAONAV_TRY(s->startTracker());
  PAONAV_ASSIGN_OR_RETURN(SocketOptions testClient, s->clientOptions("hil-command"));
  PAONAV_ASSIGN_OR_RETURN(auto req, Requester::connect(loopbackEndpoint(s->commandPort_), testClient));
  s->requester_.emplace(std::move(req));
  s->navThread_ = std::thread([p = s.get()] { p->navLoop(); });
  return s;
}

Result<std::unique_ptr<LoopbackSystem>> LoopbackSystem::startTracking(const std::string& name,
                                                                      const std::string& scenarioToml) {
  HilOptions o;
  o.name = name;
  o.scenarioToml = scenarioToml;
  PAONAV_ASSIGN_OR_RETURN(auto sys, start(o));
  auto wf = sys->runWorkflowToTracking();
  if (!wf) return Error(wf.error().code, wf.error().message + "\n" + sys->logs());
  sys->workflow_ = *wf;
  return sys;
}

Status LoopbackSystem::makeKeys() {
  const std::string dir = keyDir();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Error(ErrorCode::kIo, "cannot create " + dir + ": " + ec.message());
  for (const char* id : {"paonavd", "tracker", "marker", "hil-command", "hil-watch", "web"})
    PAONAV_TRY(writeKeyPair(dir, id));
  auto add = [&](const char* list, const char* id, KeyRole role) -> Status {
    PAONAV_ASSIGN_OR_RETURN(AllowedKey k, readPublicKeyFile(dir + "/" + id + ".pub"));
    k.role = role;
    return appendAllowList(dir + "/" + list, k);
  };
  PAONAV_TRY(add("clients.toml", "hil-command", KeyRole::kCommand));
  PAONAV_TRY(add("clients.toml", "hil-watch", KeyRole::kWatch));
  PAONAV_TRY(add("clients.toml", "web", KeyRole::kCommand));
  PAONAV_TRY(add("devices.toml", "paonavd", KeyRole::kHost));
  PAONAV_TRY(add("devices.toml", "web", KeyRole::kHost));  // the display shows the camera
  return okStatus();
}

std::vector<std::string> LoopbackSystem::securityArgs(const std::string& program) const {
  if (!options_.curve) return {"--plaintext"};
  const std::string k = keyDir() + "/";
  if (program == "paonavd")
    return {"--secret-key", k + "paonavd.key", "--allow-list", k + "clients.toml", "--tracker-key", k + "tracker.pub",
            "--marker-key", k + "marker.pub"};
  return {"--secret-key", k + program + ".key", "--allow-list", k + "devices.toml"};
}

Result<SocketOptions> LoopbackSystem::clientOptions(const std::string& id) const {
  if (!options_.curve) return SocketOptions{};
  PAONAV_ASSIGN_OR_RETURN(KeyPairFile own, readSecretKeyFile(keyDir() + "/" + id + ".key"));
  PAONAV_ASSIGN_OR_RETURN(AllowedKey server, readPublicKeyFile(keyDir() + "/paonavd.pub"));
  SocketOptions o;
  o.curve = own.keys;
  o.curve->serverKey = server.publicKey;
  return o;
}

Status LoopbackSystem::secureAsDevice(zmq::socket_t& s, bool tracker) const {
  if (!options_.curve) return okStatus();
  SecuritySettings settings;
  settings.secretKey = keyDir() + (tracker ? "/tracker.key" : "/marker.key");
  settings.allowList = keyDir() + "/devices.toml";
  PAONAV_ASSIGN_OR_RETURN(LinkSecurity security, LinkSecurity::load(settings, true));
  PAONAV_ASSIGN_OR_RETURN(SocketOptions o, security.server({}, "data", {KeyRole::kHost}));
  try {
    s.set(zmq::sockopt::zap_domain, o.zapDomain);
    s.set(zmq::sockopt::curve_server, 1);
    s.set(zmq::sockopt::curve_secretkey, o.curve->secretKey);
  } catch (const zmq::error_t& e) {
    return Error(ErrorCode::kIo, std::string("CURVE options: ") + e.what());
  }
  return okStatus();
}

LoopbackSystem::~LoopbackSystem() {
  stop_ = true;
  if (navThread_.joinable()) navThread_.join();
  // ChildProcess destructors stop the programs (SIGTERM, then SIGKILL).
}

Status LoopbackSystem::startTracker() {
  std::vector<std::string> argv{builtProgram("firmware-tracker/paonav-tracker"),
                                "--camera", scenarioArg_,
                                "--size", options_.size,
                                "--fps", std::to_string(options_.fps),
                                "--encoding", "jpeg",
                                "--publish", loopbackEndpoint(trackerPort_),
                                "--control", loopbackEndpoint(trackerControlPort_),
                                "--sim-epoch", std::to_string(epoch_)};
  for (auto& a : securityArgs("tracker")) argv.push_back(a);
  argv.insert(argv.end(), options_.trackerArgs.begin(), options_.trackerArgs.end());
  PAONAV_ASSIGN_OR_RETURN(auto p, ChildProcess::start(argv, dir_ + "/tracker.log"));
  tracker_.emplace(std::move(p));
  return okStatus();
}

Status LoopbackSystem::startMarker() {
  std::vector<std::string> argv{builtProgram("firmware-marker/paonav-marker"),
                                "--i2c", scenarioArg_,
                                "--gpio", "sim",
                                "--publish", loopbackEndpoint(markerPort_),
                                "--control", loopbackEndpoint(markerControlPort_),
                                "--sim-epoch", std::to_string(epoch_)};
  for (auto& a : securityArgs("marker")) argv.push_back(a);
  PAONAV_ASSIGN_OR_RETURN(auto p, ChildProcess::start(argv, dir_ + "/marker.log"));
  marker_.emplace(std::move(p));
  return okStatus();
}

Status LoopbackSystem::startDaemon() {
  std::vector<std::string> argv{builtProgram("host/daemon/paonavd"),
                                "--config", dir_ + "/paonavd.toml",
                                "--tracker", loopbackEndpoint(trackerPort_),
                                "--tracker-control", loopbackEndpoint(trackerControlPort_),
                                "--marker", loopbackEndpoint(markerPort_),
                                "--marker-control", loopbackEndpoint(markerControlPort_),
                                "--nav", loopbackEndpoint(navPort_),
                                "--command", loopbackEndpoint(commandPort_)};
  for (auto& a : securityArgs("paonavd")) argv.push_back(a);
  PAONAV_ASSIGN_OR_RETURN(auto p, ChildProcess::start(argv, dir_ + "/paonavd.log"));
  daemon_.emplace(std::move(p));
  return okStatus();
}

Status LoopbackSystem::restartTracker() {
  tracker_->stop();
  return startTracker();
}
Status LoopbackSystem::restartMarker() {
  marker_->stop();
  return startMarker();
}
Status LoopbackSystem::restartDaemon() {
  daemon_->stop();
  return startDaemon();
}

std::string LoopbackSystem::trackerPublishEndpoint() const { return loopbackEndpoint(trackerPort_); }
std::string LoopbackSystem::markerPublishEndpoint() const { return loopbackEndpoint(markerPort_); }
std::string LoopbackSystem::navEndpoint() const { return loopbackEndpoint(navPort_); }
std::string LoopbackSystem::commandEndpoint() const { return loopbackEndpoint(commandPort_); }

TimeNs LoopbackSystem::scenarioNow() const { return clk().now() - epoch_; }

void LoopbackSystem::sleepUntilScenario(double seconds) const { clk().sleepUntil(epoch_ + secToNs(seconds)); }

double LoopbackSystem::phaseStartS(const std::string& name) const {
  const Phase* p = scenario_.findPhase(name);
  return p ? nsToSec(p->start) : -1.0;
}
double LoopbackSystem::phaseEndS(const std::string& name) const {
  const Phase* p = scenario_.findPhase(name);
  return p ? nsToSec(p->end) : -1.0;
}

Result<v1::CommandReply> LoopbackSystem::command(const v1::Command& c, int timeoutMs) {
  v1::Command cmd = c;
  cmd.set_request_id(requestId_++);
  cmd.mutable_header()->set_device_id("hil-test");
  cmd.mutable_header()->set_role(v1::DEVICE_ROLE_CLIENT);
  std::string bytes;
  cmd.SerializeToString(&bytes);
  PAONAV_ASSIGN_OR_RETURN(std::string reply, requester_->request(bytes, timeoutMs));
  v1::CommandReply r;
  if (!r.ParseFromString(reply)) return Error(ErrorCode::kCorrupt, "unparsable reply");
  return r;
}

Result<v1::CommandReply> LoopbackSystem::calibrate(v1::CalibrationAction action) {
  v1::Command c;
  c.mutable_calibrate()->set_action(action);
  return command(c);
}

Result<v1::CommandReply> LoopbackSystem::registerApp() {
  v1::Command c;
  c.mutable_register_app();
  return command(c);
}

Result<v1::CommandReply> LoopbackSystem::track() {
  v1::Command c;
  c.mutable_track();
  return command(c);
}

Result<LoopbackSystem::WorkflowReplies> LoopbackSystem::runWorkflowToTracking() {
  WorkflowReplies out;
  auto fail = [&](const std::string& step, const Result<v1::CommandReply>& r) -> Error {
    if (!r.ok()) return r.error().wrap(step);
    return Error(ErrorCode::kPrecondition, step + " refused: " + r->message());
  };
  const auto holds = scenario_.phasesOfKind(PhaseKind::kCalibrationHold);
  if (holds.empty()) return Error(ErrorCode::kInvalidArgument, "scenario has no calibration poses");
  sleepUntilScenario(nsToSec(holds.front()->start) - 0.8);
  auto start = calibrate(v1::CALIBRATION_ACTION_START);
  if (!start.ok() || start->code() != v1::REPLY_CODE_OK) return fail("calibrate start", start);
  sleepUntilScenario(nsToSec(holds.back()->end) + 0.1);
  // As `paonav calibrate` does once the poses are done: solve with what was
  // collected, provided it is enough for a determined solution.
  v1::Command solveCmd;
  solveCmd.mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_SOLVE);
  solveCmd.mutable_calibrate()->set_min_pairs(std::min<uint32_t>(6, static_cast<uint32_t>(holds.size())));
  auto solve = command(solveCmd);
  if (!solve.ok() || solve->code() != v1::REPLY_CODE_OK) return fail("calibrate solve", solve);
  out.calibration = *solve;
  sleepUntilScenario(phaseEndS("registration") - 0.2);
  auto reg = registerApp();
  if (!reg.ok() || reg->code() != v1::REPLY_CODE_OK) return fail("register", reg);
  out.registration = *reg;
  sleepUntilScenario(nsToSec(scenario_.trackingStart()));
  auto tr = track();
  if (!tr.ok() || tr->code() != v1::REPLY_CODE_OK) return fail("track", tr);
  out.tracking = *tr;
  return out;
}

void LoopbackSystem::navLoop() {
  auto options = clientOptions("hil-watch");
  if (!options) return;
  auto sub = Subscriber::connect({loopbackEndpoint(navPort_)}, {"nav", "health"}, *options);
  if (!sub) return;
  while (!stop_) {
    auto m = sub->receive(50);
    if (!m.ok() || !*m) continue;
    if ((*m)->topic == "health") {
      v1::DeviceHealth h;
      if (!h.ParseFromString((*m)->payload)) continue;
      std::lock_guard lock(navMutex_);
      health_ = std::move(h);
      continue;
    }
    NavSample s;
    s.received = clk().now();
    if (!s.nav.ParseFromString((*m)->payload)) continue;
    std::lock_guard lock(navMutex_);
    nav_.push_back(std::move(s));
  }
}

std::vector<NavSample> LoopbackSystem::nav() const {
  std::lock_guard lock(navMutex_);
  return nav_;
}

std::vector<NavSample> LoopbackSystem::navBetween(TimeNs from, TimeNs to) const {
  std::lock_guard lock(navMutex_);
  std::vector<NavSample> out;
  for (const NavSample& s : nav_)
    if (s.received >= from && s.received < to) out.push_back(s);
  return out;
}

void LoopbackSystem::clearNav() {
  std::lock_guard lock(navMutex_);
  nav_.clear();
}

std::optional<v1::DeviceHealth> LoopbackSystem::daemonHealth() const {
  std::lock_guard lock(navMutex_);
  return health_;
}

Status LoopbackSystem::startWeb() {
  if (web_) return Error(ErrorCode::kPrecondition, "paonav-web is already running");
  webPort_ = testing::freeTcpPort();
  if (webPort_ <= 0) return Error(ErrorCode::kUnavailable, "no free TCP port for paonav-web");
  std::vector<std::string> argv{builtProgram("tools/web/paonav-web"),
                                "--listen", "127.0.0.1:" + std::to_string(webPort_),
                                "--nav", loopbackEndpoint(navPort_),
                                "--command", loopbackEndpoint(commandPort_),
                                "--frames", loopbackEndpoint(trackerPort_)};
  if (options_.curve) {
    const std::string k = keyDir() + "/";
    argv.insert(argv.end(), {"--secret-key", k + "web.key", "--paonavd-key", k + "paonavd.pub", "--tracker-key",
                             k + "tracker.pub"});
  } else {
    argv.push_back("--plaintext");
  }
  PAONAV_ASSIGN_OR_RETURN(auto p, ChildProcess::start(argv, dir_ + "/web.log"));
  web_.emplace(std::move(p));
  // It prints one line with the page's address once it serves.
  const TimeNs deadline = clk().now() + 10 * kNsPerSec;
  while (web_->log().find("page at") == std::string::npos) {
    if (!web_->running() || clk().now() > deadline)
      return Error(ErrorCode::kUnavailable, "paonav-web did not start: " + web_->log());
    clk().sleepUntil(clk().now() + 20 * kNsPerMs);
  }
  return okStatus();
}

std::string LoopbackSystem::webUrl() const {
  return web_ ? "http://127.0.0.1:" + std::to_string(webPort_) : std::string();
}

std::string LoopbackSystem::logs() const {
  std::string out;
  for (const auto* p : {&tracker_, &marker_, &daemon_, &web_})
    if (*p) {
      std::string l = (*p)->log();
      if (l.size() > 4000) l = "..." + l.substr(l.size() - 4000);
      out += "---- " + (*p)->logPath() + "\n" + l;
    }
  return out;
}

std::string scenarioToml(const ShortWorkflow& w) {
  std::ostringstream os;
  os << "name = \"" << w.name << "\"\nseed = " << w.seed << "\n"
     << "[motion]\nidle_s = 2.0\ncalibration_poses = " << w.calibrationPoses
     << "\ncalibration_move_s = 0.8\ncalibration_hold_s = 1.5\ntransfer_s = 1.5\nregistration_s = 3.0\n"
     << "attach_s = 3.0\nreorientations = " << w.reorientations << "\nreorient_move_s = 1.0\nreorient_hold_s = "
     << w.reorientHoldS << "\nend_s = 1.0\n"
     << w.motionExtra << "\n"
     << w.tables << "\n";
  return os.str();
}

AcetabularOrientation truthAt(const LoopbackSystem& sys, const v1::NavState& nav) {
  return sys.scenario().acetabularOrientation(nav.header().capture_time_ns() - sys.epoch());
}

}  // namespace paonav::hil
